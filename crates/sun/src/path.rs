//! The sun's path over a period: one sun position at the middle of each
//! time step, kept where the sun is up. Each kept step is one direction of
//! a global direction set (ADR 0006): a per-direction backend answers all
//! points for it at once.

use glam::DVec3;

use crate::position::{sun_position, Location, SunPosition};
use crate::time::{Period, Step, TimeStep, UtcOffset};
use crate::SunError;

/// One step in which the sun is up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunSample {
    /// The step.
    pub step: TimeStep,
    /// The sun at its middle.
    pub position: SunPosition,
    /// Its apparent direction, unit, true east-north-up.
    pub enu: DVec3,
}

/// The steps of a period in which the sun is up, in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct SunPath {
    /// The steps with the sun up.
    pub samples: Vec<SunSample>,
    /// Steps in the period, sun up or not.
    pub steps: usize,
}

impl SunPath {
    /// The sun at the middle of each `step` of `period` (local standard
    /// time at `offset`) at `location`.
    pub fn new(
        location: &Location,
        offset: UtcOffset,
        period: &Period,
        step: Step,
    ) -> Result<SunPath, SunError> {
        let mut samples = Vec::new();
        let mut steps = 0;
        for s in period.steps(step) {
            steps += 1;
            let position = sun_position(location, offset, s.middle_s())?;
            if position.is_up() {
                samples.push(SunSample {
                    step: s,
                    position,
                    enu: position.enu(),
                });
            }
        }
        Ok(SunPath { samples, steps })
    }

    /// Hours with the sun up (the day length summed over the period).
    pub fn hours_up(&self) -> f64 {
        self.samples.iter().map(|s| s.step.hours()).sum()
    }

    /// The distinct step lengths (seconds), longest first: every step but
    /// perhaps the last one has the period's step.
    pub fn step_lengths(&self) -> Vec<u32> {
        let mut l: Vec<u32> = self.samples.iter().map(|s| s.step.seconds).collect();
        l.sort_unstable_by(|a, b| b.cmp(a));
        l.dedup();
        l
    }
}
