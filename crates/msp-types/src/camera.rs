//! A pinhole camera's model: its image size and intrinsics, shared by a depth camera's
//! renderer (msp-plant) and a feature extractor (msp-vision).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// A pinhole camera's image size and intrinsics (pixels). The optical frame: `z` forward, `x`
/// right (the image's columns), `y` down (its rows).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
}

impl Intrinsics {
    /// A Kinect v2-like depth camera: 512 x 424 pixels, 70.6 x 60 degrees of view.
    pub fn kinect_v2() -> Self {
        Self {
            width: 512,
            height: 424,
            fx: 365.5,
            fy: 365.5,
            cx: 255.5,
            cy: 211.5,
        }
    }
}

impl Intrinsics {
    /// The ray through pixel `(u, v)` (column, row) in the camera frame, scaled to `z = 1`:
    /// a point at depth `z` on it is `z` times this.
    pub fn ray(&self, u: u32, v: u32) -> Vector3<f64> {
        Vector3::new(
            (f64::from(u) - self.cx) / self.fx,
            (f64::from(v) - self.cy) / self.fy,
            1.0,
        )
    }

    /// The point at depth `z` (along the optical axis) behind pixel `(u, v)`, camera frame.
    pub fn back_project(&self, u: u32, v: u32, z: f64) -> Vector3<f64> {
        self.ray(u, v) * z
    }

    /// The pixel coordinates `(u, v)` of camera-frame point `p` (`None` behind the camera).
    pub fn project(&self, p: &Vector3<f64>) -> Option<(f64, f64)> {
        (p.z > 0.0).then(|| (self.cx + self.fx * p.x / p.z, self.cy + self.fy * p.y / p.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pixel_s_ray_back_projects_and_projects_back() {
        let i = Intrinsics::kinect_v2();
        let p = i.back_project(300, 100, 0.8);
        assert!((p.z - 0.8).abs() < 1e-15);
        let (u, v) = i.project(&p).unwrap();
        assert!((u - 300.0).abs() < 1e-9 && (v - 100.0).abs() < 1e-9);
        assert_eq!(i.project(&Vector3::new(0.0, 0.0, -1.0)), None);
        // The principal point's ray is the optical axis.
        let c = Intrinsics {
            cx: 256.0,
            cy: 212.0,
            ..i
        };
        assert_eq!(c.ray(256, 212), Vector3::z());
    }
}
