//! Cameras in the scene's local frame (east, north, up; metres).
//!
//! Pixel (0, 0) is the top-left corner of the image; pixel centres are at
//! `(x + 0.5, y + 0.5)`. The field of view is vertical.

use glam::Vec3;

use crate::RenderError;

/// Largest image side accepted, pixels.
const MAX_SIDE: u32 = 16384;
/// Elevation of the automatic oblique view, degrees.
const OBLIQUE_ELEVATION_DEG: f32 = 35.0;
/// Azimuth the automatic view looks from (clockwise from north): south-west.
const OBLIQUE_FROM_AZIMUTH_DEG: f32 = 225.0;
/// Free border around the framed bounding box, as a fraction of the view.
const FRAME_MARGIN: f32 = 0.05;

/// How rays leave the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// From the eye, `tan_half_fov_y` being the half height of the image
    /// plane at distance 1.
    Perspective {
        /// tan of half the vertical field of view.
        tan_half_fov_y: f32,
    },
    /// Parallel rays along `forward` (the plan view); the image is
    /// `2 × half_height_m` metres tall.
    Orthographic {
        /// Half the image height in metres.
        half_height_m: f32,
    },
}

/// A camera: position, orthonormal axes and image size.
///
/// Invariant: `forward`, `right` and `up` are unit vectors, pairwise
/// orthogonal (right = forward × world up for look-at cameras), the size is
/// 1..=16384 on each side, and the projection's scale is positive and finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    projection: Projection,
    width: u32,
    height: u32,
}

impl Camera {
    /// A perspective camera at `eye_local` looking at `target_local` with a
    /// vertical field of view of `fov_y_deg`; the image's up is the world's
    /// up (north when looking straight down).
    pub fn look_at(
        eye_local: Vec3,
        target_local: Vec3,
        fov_y_deg: f32,
        width: u32,
        height: u32,
    ) -> Result<Camera, RenderError> {
        check_size(width, height)?;
        if !(fov_y_deg > 0.0 && fov_y_deg < 170.0) {
            return Err(RenderError::BadFov(fov_y_deg));
        }
        let forward = (target_local - eye_local).normalize_or_zero();
        if !eye_local.is_finite() || !target_local.is_finite() || forward == Vec3::ZERO {
            return Err(RenderError::BadCamera {
                eye: eye_local.to_array(),
                target: target_local.to_array(),
            });
        }
        let (right, up) = axes(forward);
        Ok(Camera {
            eye: eye_local,
            forward,
            right,
            up,
            projection: Projection::Perspective {
                tan_half_fov_y: (fov_y_deg.to_radians() * 0.5).tan(),
            },
            width,
            height,
        })
    }

    /// The automatic view: from the south-west at 35° elevation, looking at
    /// the centre of the box `lo..hi`, as close as the whole box fits.
    pub fn oblique(
        lo: Vec3,
        hi: Vec3,
        fov_y_deg: f32,
        width: u32,
        height: u32,
    ) -> Result<Camera, RenderError> {
        let centre = (lo + hi) * 0.5;
        let (az, el) = (
            OBLIQUE_FROM_AZIMUTH_DEG.to_radians(),
            OBLIQUE_ELEVATION_DEG.to_radians(),
        );
        let towards_eye = Vec3::new(az.sin() * el.cos(), az.cos() * el.cos(), el.sin());
        // a camera at unit distance gives the axes; then move it back
        let probe = Camera::look_at(centre + towards_eye, centre, fov_y_deg, width, height)?;
        let tan_y = (fov_y_deg.to_radians() * 0.5).tan() * (1.0 - FRAME_MARGIN);
        let tan_x = tan_y * probe.aspect();
        // each corner q (relative to the centre) must satisfy
        // |q·right| <= tan_x (d + q·forward), likewise for up
        let mut distance = 0.0f32;
        for corner in corners(lo, hi) {
            let q = corner - centre;
            let f = q.dot(probe.forward);
            distance = distance
                .max(q.dot(probe.right).abs() / tan_x - f)
                .max(q.dot(probe.up).abs() / tan_y - f);
        }
        let distance = distance.max(1.0);
        Camera::look_at(
            centre + towards_eye * distance,
            centre,
            fov_y_deg,
            width,
            height,
        )
    }

    /// The plan view: parallel rays straight down, north up, framing the
    /// box `lo..hi`.
    pub fn top(lo: Vec3, hi: Vec3, width: u32, height: u32) -> Result<Camera, RenderError> {
        check_size(width, height)?;
        if !lo.is_finite() || !hi.is_finite() {
            return Err(RenderError::EmptyScene);
        }
        let centre = (lo + hi) * 0.5;
        let aspect = width as f32 / height as f32;
        let half = ((hi.y - lo.y) * 0.5)
            .max((hi.x - lo.x) * 0.5 / aspect)
            .max(0.5)
            / (1.0 - FRAME_MARGIN);
        Ok(Camera {
            // above everything: rays start here and go down
            eye: Vec3::new(centre.x, centre.y, hi.z + 10.0),
            forward: Vec3::NEG_Z,
            right: Vec3::X,
            up: Vec3::Y,
            projection: Projection::Orthographic {
                half_height_m: half,
            },
            width,
            height,
        })
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Width over height.
    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    /// The eye (perspective) or the centre of the ray plane (plan view).
    pub fn eye(&self) -> Vec3 {
        self.eye
    }

    /// The viewing direction (unit).
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// The side of one pixel in metres, seen at `distance` along a ray
    /// (perspective: at the image centre; plan view: everywhere the same).
    pub fn pixel_size_m(&self, distance: f32) -> f32 {
        match self.projection {
            Projection::Perspective { tan_half_fov_y } => {
                2.0 * tan_half_fov_y * distance / self.height as f32
            }
            Projection::Orthographic { half_height_m } => 2.0 * half_height_m / self.height as f32,
        }
    }

    /// The ray through image point `(x, y)` (pixels, continuous): origin and
    /// unit direction.
    pub fn ray(&self, x: f32, y: f32) -> (Vec3, Vec3) {
        let ndc_x = 2.0 * x / self.width as f32 - 1.0;
        let ndc_y = 1.0 - 2.0 * y / self.height as f32;
        match self.projection {
            Projection::Perspective { tan_half_fov_y } => {
                let d = self.forward
                    + self.right * (ndc_x * tan_half_fov_y * self.aspect())
                    + self.up * (ndc_y * tan_half_fov_y);
                (self.eye, d.normalize())
            }
            Projection::Orthographic { half_height_m } => {
                let o = self.eye
                    + self.right * (ndc_x * half_height_m * self.aspect())
                    + self.up * (ndc_y * half_height_m);
                (o, self.forward)
            }
        }
    }

    /// Where a local point appears in the image (pixels, continuous; the
    /// inverse of [`Camera::ray`]), or `None` when it lies behind the camera
    /// or outside the image. Says nothing about whether it is hidden.
    pub fn project(&self, p_local: Vec3) -> Option<(f32, f32)> {
        let q = p_local - self.eye;
        let depth = q.dot(self.forward);
        if depth <= 0.0 {
            return None;
        }
        let (sx, sy) = match self.projection {
            Projection::Perspective { tan_half_fov_y } => (
                depth * tan_half_fov_y * self.aspect(),
                depth * tan_half_fov_y,
            ),
            Projection::Orthographic { half_height_m } => {
                (half_height_m * self.aspect(), half_height_m)
            }
        };
        let ndc_x = q.dot(self.right) / sx;
        let ndc_y = q.dot(self.up) / sy;
        let x = (ndc_x + 1.0) * 0.5 * self.width as f32;
        let y = (1.0 - ndc_y) * 0.5 * self.height as f32;
        let inside =
            (0.0..self.width as f32).contains(&x) && (0.0..self.height as f32).contains(&y);
        inside.then_some((x, y))
    }
}

/// Right and up for a view direction; world up, or north when looking
/// (almost) straight up or down.
fn axes(forward: Vec3) -> (Vec3, Vec3) {
    let world_up = if forward.z.abs() > 0.999 {
        Vec3::Y
    } else {
        Vec3::Z
    };
    let right = forward.cross(world_up).normalize();
    (right, right.cross(forward))
}

fn check_size(width: u32, height: u32) -> Result<(), RenderError> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(RenderError::BadSize { width, height });
    }
    Ok(())
}

fn corners(lo: Vec3, hi: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|i| {
        Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn project_inverts_ray() {
        let cam =
            Camera::look_at(Vec3::new(-50.0, -40.0, 30.0), Vec3::ZERO, 40.0, 320, 200).unwrap();
        for (x, y) in [(10.5, 20.5), (160.0, 100.0), (300.25, 190.75)] {
            let (o, d) = cam.ray(x, y);
            let (px, py) = cam.project(o + d * 37.0).unwrap();
            assert!((px - x).abs() < 1e-2 && (py - y).abs() < 1e-2, "{px},{py}");
        }
        assert_eq!(cam.project(Vec3::new(-100.0, -80.0, 60.0)), None, "behind");
        let top = Camera::top(Vec3::splat(-10.0), Vec3::splat(10.0), 100, 50).unwrap();
        let (o, d) = top.ray(25.0, 10.0);
        assert_eq!(d, Vec3::NEG_Z);
        let (px, py) = top.project(o + d * 3.0).unwrap();
        assert!((px - 25.0).abs() < 1e-3 && (py - 10.0).abs() < 1e-3);
    }

    #[test]
    fn oblique_view_frames_the_box_from_the_south_west() {
        let (lo, hi) = (Vec3::new(-100.0, -60.0, 0.0), Vec3::new(100.0, 60.0, 40.0));
        let cam = Camera::oblique(lo, hi, 40.0, 400, 250).unwrap();
        assert!(cam.eye().x < 0.0 && cam.eye().y < 0.0, "south-west");
        let elevation = (-cam.forward().z).asin().to_degrees();
        assert!((elevation - 35.0).abs() < 0.01, "{elevation}");
        for c in corners(lo, hi) {
            assert!(cam.project(c).is_some(), "corner {c} outside");
        }
    }

    #[test]
    fn bad_cameras_are_errors() {
        assert!(Camera::look_at(Vec3::ONE, Vec3::ONE, 40.0, 10, 10).is_err());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::ONE, 0.0, 10, 10).is_err());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::ONE, 40.0, 0, 10).is_err());
    }
}
