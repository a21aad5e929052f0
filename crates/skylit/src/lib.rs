//! The skylit library: typed options in, pipeline runs, summaries out.
