//! The crate's one error enum. Primitives, materials and images are named by
//! their index in the [`ExportModel`](crate::ExportModel) lists, vertices by
//! their index in the primitive.

use std::path::PathBuf;

/// Everything that can stop an export.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// A vertex attribute has a different length than `positions_local`.
    #[error("primitive {primitive}: {attribute} has {found} values, positions have {expected}")]
    AttributeLength {
        /// Index into `ExportModel::primitives`.
        primitive: usize,
        /// Attribute name as in the input type (`normals_local`, `uv0`, …).
        attribute: &'static str,
        /// Length found.
        found: usize,
        /// Length of `positions_local`.
        expected: usize,
    },
    /// The index list is not a whole number of triangles.
    #[error("primitive {primitive}: {count} indices is not a multiple of 3")]
    IndexCount {
        /// Index into `ExportModel::primitives`.
        primitive: usize,
        /// Number of indices found.
        count: usize,
    },
    /// An index points past the last vertex.
    #[error(
        "primitive {primitive}: index {position} is {index}, but there are {vertices} vertices"
    )]
    IndexOutOfRange {
        /// Index into `ExportModel::primitives`.
        primitive: usize,
        /// Position in the index list.
        position: usize,
        /// The bad vertex index.
        index: u32,
        /// Number of vertices of the primitive.
        vertices: usize,
    },
    /// A value is NaN or infinite where glTF needs finite numbers.
    #[error("primitive {primitive}: vertex {vertex}: {attribute} is not finite")]
    NonFinite {
        /// Index into `ExportModel::primitives`.
        primitive: usize,
        /// Attribute name as in the input type.
        attribute: &'static str,
        /// Vertex index.
        vertex: usize,
    },
    /// The model's origin is NaN or infinite.
    #[error("origin {origin:?} is not finite")]
    NonFiniteOrigin {
        /// The origin given.
        origin: [f64; 3],
    },
    /// A normal has (almost) zero length and cannot be normalised.
    #[error("primitive {primitive}: vertex {vertex}: normal has zero length")]
    ZeroNormal {
        /// Index into `ExportModel::primitives`.
        primitive: usize,
        /// Vertex index.
        vertex: usize,
    },
    /// A primitive names a material that does not exist.
    #[error("primitive {primitive}: material {material} does not exist ({materials} materials)")]
    MaterialOutOfRange {
        /// Index into `ExportModel::primitives`.
        primitive: usize,
        /// The bad material index.
        material: u32,
        /// Number of materials.
        materials: usize,
    },
    /// A material names an image that does not exist.
    #[error("material {material} ({name}): image {image} does not exist ({images} images)")]
    ImageOutOfRange {
        /// Index into `ExportModel::materials`.
        material: usize,
        /// Material name.
        name: String,
        /// The bad image index.
        image: u32,
        /// Number of images.
        images: usize,
    },
    /// A material uses a texture coordinate set other than 0 and 1.
    #[error(
        "material {material} ({name}): texture coordinate set {set} is not supported (0 or 1)"
    )]
    TexCoordSet {
        /// Index into `ExportModel::materials`.
        material: usize,
        /// Material name.
        name: String,
        /// The set asked for.
        set: u32,
    },
    /// A primitive's material samples a texture coordinate set the primitive lacks.
    #[error(
        "primitive {primitive}: material {material} reads TEXCOORD_{set}, but uv{set} is missing"
    )]
    MissingTexCoord {
        /// Index into `ExportModel::primitives`.
        primitive: usize,
        /// Index into `ExportModel::materials`.
        material: u32,
        /// The missing set.
        set: u32,
    },
    /// A vertex names a feature that is not in `ExportModel::features`.
    #[error("primitive {primitive}: vertex {vertex}: feature id {id} does not exist ({features} features)")]
    FeatureOutOfRange {
        /// Index into `ExportModel::primitives`.
        primitive: usize,
        /// Vertex index.
        vertex: usize,
        /// The bad feature id.
        id: u32,
        /// Number of features.
        features: usize,
    },
    /// A feature id is too large to be stored exactly in a FLOAT attribute
    /// (glTF forbids UNSIGNED_INT for application-specific attributes).
    #[error("primitive {primitive}: feature id {id} exceeds 2^24, the largest exact FLOAT id; split the model")]
    FeatureIdTooLarge {
        /// Index into `ExportModel::primitives`.
        primitive: usize,
        /// The feature id.
        id: u32,
    },
    /// Image bytes do not start with the signature of the declared type.
    #[error("image {image} ({name}): bytes are not {mime}")]
    ImageSignature {
        /// Index into `ExportModel::images`.
        image: usize,
        /// Image name.
        name: String,
        /// The declared MIME type.
        mime: &'static str,
    },
    /// Primitives merged into one disagree on which attributes they carry.
    #[error("merging primitives of material {material}: some have {attribute}, some do not")]
    MergeMismatch {
        /// The material shared by the merged primitives.
        material: u32,
        /// Attribute name as in the input type.
        attribute: &'static str,
    },
    /// A count or byte length does not fit the container's 32-bit fields.
    #[error("{what} is too large for glTF ({size} > {limit})")]
    TooLarge {
        /// What overflowed.
        what: &'static str,
        /// The size found.
        size: u64,
        /// The limit.
        limit: u64,
    },
    /// A grey image's value count does not match its size.
    #[error("image {width}x{height} needs {} values, got {values}", *width as u64 * *height as u64)]
    ImageSize {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// Number of values given.
        values: usize,
    },
    /// A grey image value is NaN.
    #[error("image value {index} is NaN")]
    NanPixel {
        /// Index into the value list (row-major).
        index: usize,
    },
    /// The PNG encoder failed.
    #[error("PNG encoding failed: {0}")]
    Png(#[from] png::EncodingError),
    /// The glTF JSON could not be serialised.
    #[error("glTF JSON serialisation failed: {0}")]
    Json(#[from] serde_json::Error),
    /// A GLB being read back is malformed.
    #[error("not a valid GLB: {reason}")]
    BadGlb {
        /// What was wrong.
        reason: String,
    },
    /// An output name would leave the output folder or is not a file name.
    #[error("output name {name:?}: {reason}")]
    BadOutputName {
        /// The name given.
        name: String,
        /// Why it was refused.
        reason: &'static str,
    },
    /// An output would replace one of the inputs.
    #[error("{}: is an input ({}); choose another output name", output.display(), input.display())]
    OutputIsInput {
        /// The output asked for.
        output: PathBuf,
        /// The input it names.
        input: PathBuf,
    },
    /// An output names a folder, not a file.
    #[error("{}: is a folder; name an output file", path.display())]
    OutputIsFolder {
        /// The output asked for.
        path: PathBuf,
    },
    /// An output's extension does not match what is written into it.
    #[error("{}: this writes {writes}; name it .{}", path.display(), extensions.join(" or ."))]
    WrongExtension {
        /// The output asked for.
        path: PathBuf,
        /// What is written (`a binary glTF (GLB)`, …).
        writes: &'static str,
        /// The extensions that fit, without the dot.
        extensions: &'static [&'static str],
    },
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}
