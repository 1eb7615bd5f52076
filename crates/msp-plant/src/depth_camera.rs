//! A depth camera looking at the workpiece: a pinhole model ray-casting the hole in 3D (the
//! face around the mouth, the conical wall, the flat floor) and the tool (a cylinder that
//! occludes what lies behind it), with a depth noise that grows with distance, pixels lost
//! at grazing angles and flying pixels at depth edges. Each image carries its ground truth:
//! the surface every pixel saw.
//!
//! **Frames.** The world is planar; the camera sees it in the *task frame in 3D*: `x` the
//! depth axis and `y` the lateral axis of the task frame (the section plane), `z = x × y`
//! out of it. The hole is axisymmetric about its axis `a`, which lies in the section plane,
//! so its section is the world's. The camera's pose is `T_R^C`
//! ([`DepthCameraConfig::camera_in_task`]: camera coordinates to the task frame), its
//! optical frame `z` forward, `x` right, `y` down (the usual pinhole convention); a depth is
//! the hit's `z` in that frame, as depth cameras report it.
//!
//! **The default pose** ([`DepthCameraConfig::kinect_default`]): 0.5 m from the mouth,
//! looking at it 15 degrees off the hole's axis from the +lateral side. On the axis, the
//! walls (7.1 degrees from it for workpiece 1) would be seen at 83 degrees of incidence and
//! lost; 15 degrees off, the far (-lateral) wall is seen at about 68 degrees, the far part of
//! the floor is in view past the near rim (80 mm down, 21 mm across), and the face at 15
//! degrees.

use nalgebra::{Vector2, Vector3};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use msp_types::RigidTransform;

use crate::error::{PlantError, Result, positive};
use crate::workpiece::WorkpieceConfig;

pub use msp_types::Intrinsics;

/// How the depth readings err.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepthNoise {
    /// The depth noise's standard deviation at 1 m, m; it grows with the square of the
    /// depth (a time-of-flight or structured-light camera's law).
    pub sigma_at_1m_m: f64,
    /// Pixels whose surface is seen at a larger angle of incidence are lost, rad.
    pub max_incidence_rad: f64,
    /// The chance that a pixel at a depth edge reads a mix of its two sides (a flying pixel).
    pub flying_pixel_probability: f64,
    /// A depth step between neighbouring pixels larger than this is an edge, m.
    pub edge_jump_m: f64,
    /// Nearer than this, nothing is read, m.
    pub min_range_m: f64,
    /// Farther than this, nothing is read, m.
    pub max_range_m: f64,
}

impl DepthNoise {
    /// A Kinect v2-like camera: 1.5 mm at 1 m, lost beyond 80 degrees of incidence, a third
    /// of the edge pixels flying, 0.3 to 4.5 m of range (a Kinect v2 reads from 0.5 m; the
    /// nearer limit here keeps the whole face of the default pose, 0.5 m from the mouth, in
    /// range).
    pub fn kinect_v2() -> Self {
        Self {
            sigma_at_1m_m: 1.5e-3,
            max_incidence_rad: 80f64.to_radians(),
            flying_pixel_probability: 0.3,
            edge_jump_m: 0.02,
            min_range_m: 0.3,
            max_range_m: 4.5,
        }
    }

    /// No noise, nothing lost but what the range and the incidence limit exclude.
    pub fn ideal() -> Self {
        Self {
            sigma_at_1m_m: 0.0,
            flying_pixel_probability: 0.0,
            ..Self::kinect_v2()
        }
    }
}

/// The depth camera's model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepthCameraConfig {
    /// Image size and intrinsics.
    pub intrinsics: Intrinsics,
    /// The camera's pose in the task frame, `T_R^C` (module docs).
    pub camera_in_task: RigidTransform,
    /// The readings' errors.
    pub noise: DepthNoise,
    /// The workpiece's face around the mouth, a disk of this radius, m.
    pub face_radius_m: f64,
    /// The tool's length behind its tip, m.
    pub tool_length_m: f64,
}

impl DepthCameraConfig {
    /// The Kinect v2-like camera at the default pose (module docs) for a mouth at
    /// `mouth` (task frame) with the hole's axis `a` along +x.
    pub fn kinect_default(mouth: Vector2<f64>) -> Self {
        Self {
            intrinsics: Intrinsics::kinect_v2(),
            camera_in_task: oblique_pose(mouth, 0.5, 15f64.to_radians()),
            noise: DepthNoise::kinect_v2(),
            face_radius_m: 0.08,
            tool_length_m: 0.176,
        }
    }
}

/// A camera `distance` from `mouth`, looking at it `off_axis` off the hole's axis (+x) from
/// the +lateral side, its image x axis along the task frame's `z`.
pub fn oblique_pose(mouth: Vector2<f64>, distance: f64, off_axis: f64) -> RigidTransform {
    let m = Vector3::new(mouth.x, mouth.y, 0.0);
    let eye = m + Vector3::new(-off_axis.cos(), off_axis.sin(), 0.0) * distance;
    let z = (m - eye).normalize();
    let x = Vector3::z();
    let y = z.cross(&x);
    let r = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
    let iso = nalgebra::Isometry3::from_parts(
        eye.into(),
        nalgebra::UnitQuaternion::from_rotation_matrix(&r),
    );
    RigidTransform::from_isometry(&iso).unwrap_or_default()
}

/// What the camera looks at: the hole at its current pose and the tool.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoleScene {
    /// The mouth's centre, task frame, m.
    pub mouth: Vector2<f64>,
    /// The hole's axis, unit, pointing into the hole.
    pub axis: Vector2<f64>,
    /// The hole's and the tool's sizes.
    pub workpiece: WorkpieceConfig,
    /// The tool's tip centre, task frame, m (`None`: no tool in view).
    pub tool_tip: Option<Vector2<f64>>,
}

/// The surface a pixel's ray hit: the ground truth of the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Surface {
    /// Nothing within range.
    None,
    /// The workpiece's face around the mouth.
    Face,
    /// The hole's conical wall.
    Wall,
    /// The hole's floor.
    Floor,
    /// The tool.
    Tool,
}

/// One depth image and its ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Depth of each pixel, row by row, m; NaN where nothing was read.
    pub depth_m: Vec<f32>,
    /// The surface each pixel's ray hit before noise and losses.
    pub truth: Vec<Surface>,
    /// The depths before the flying pixels (their edges are found in these).
    before_flying: Vec<f32>,
}

impl DepthImage {
    /// An empty image of `width` x `height` (the buffers reused by every render).
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            depth_m: vec![f32::NAN; n],
            truth: vec![Surface::None; n],
            before_flying: vec![f32::NAN; n],
        }
    }

    /// The depth at pixel `(u, v)` (column, row); NaN when lost or outside.
    pub fn at(&self, u: u32, v: u32) -> f32 {
        if u < self.width && v < self.height {
            self.depth_m[(v * self.width + u) as usize]
        } else {
            f32::NAN
        }
    }

    /// How many pixels read something.
    pub fn valid(&self) -> usize {
        self.depth_m.iter().filter(|d| d.is_finite()).count()
    }
}

/// A validated depth camera (a [`DepthCameraConfig`] checked once).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthCamera {
    config: DepthCameraConfig,
}

/// A ray's hit: distance along the unit ray, the surface, its unit normal.
#[derive(Debug, Clone, Copy)]
struct Hit {
    t: f64,
    surface: Surface,
    normal: Vector3<f64>,
}

fn nearer(best: Option<Hit>, t: f64, surface: Surface, normal: Vector3<f64>) -> Option<Hit> {
    match best {
        Some(b) if b.t <= t => Some(b),
        _ if t > 0.0 => Some(Hit { t, surface, normal }),
        _ => best,
    }
}

impl DepthCamera {
    /// Checks the config.
    ///
    /// # Errors
    /// [`PlantError::InvalidConfig`] naming the field: an empty image, a focal length that
    /// is not positive, a principal point outside the image, noise or ranges out of range.
    pub fn new(config: DepthCameraConfig) -> Result<Self> {
        let i = &config.intrinsics;
        positive("depth_camera.intrinsics.width", f64::from(i.width))?;
        positive("depth_camera.intrinsics.height", f64::from(i.height))?;
        positive("depth_camera.intrinsics.fx", i.fx)?;
        positive("depth_camera.intrinsics.fy", i.fy)?;
        for (field, c, n) in [
            ("depth_camera.intrinsics.cx", i.cx, i.width),
            ("depth_camera.intrinsics.cy", i.cy, i.height),
        ] {
            if !(c.is_finite() && (0.0..=f64::from(n)).contains(&c)) {
                return Err(PlantError::InvalidConfig {
                    field: field.into(),
                    value: c,
                    requirement: "inside the image",
                });
            }
        }
        let n = &config.noise;
        if !(n.sigma_at_1m_m.is_finite() && n.sigma_at_1m_m >= 0.0) {
            return Err(PlantError::InvalidConfig {
                field: "depth_camera.noise.sigma_at_1m_m".into(),
                value: n.sigma_at_1m_m,
                requirement: "finite and not negative",
            });
        }
        if !(n.max_incidence_rad > 0.0 && n.max_incidence_rad <= core::f64::consts::FRAC_PI_2) {
            return Err(PlantError::InvalidConfig {
                field: "depth_camera.noise.max_incidence_rad".into(),
                value: n.max_incidence_rad,
                requirement: "in (0, pi/2]",
            });
        }
        if !(0.0..=1.0).contains(&n.flying_pixel_probability) {
            return Err(PlantError::InvalidConfig {
                field: "depth_camera.noise.flying_pixel_probability".into(),
                value: n.flying_pixel_probability,
                requirement: "a probability in [0, 1]",
            });
        }
        positive("depth_camera.noise.edge_jump_m", n.edge_jump_m)?;
        positive("depth_camera.noise.max_range_m", n.max_range_m)?;
        if !(n.min_range_m >= 0.0 && n.min_range_m < n.max_range_m) {
            return Err(PlantError::InvalidConfig {
                field: "depth_camera.noise.min_range_m".into(),
                value: n.min_range_m,
                requirement: "not negative and below max_range_m",
            });
        }
        positive("depth_camera.face_radius_m", config.face_radius_m)?;
        positive("depth_camera.tool_length_m", config.tool_length_m)?;
        Ok(Self { config })
    }

    /// The config.
    pub fn config(&self) -> &DepthCameraConfig {
        &self.config
    }

    /// An image buffer of this camera's size.
    pub fn image(&self) -> DepthImage {
        DepthImage::new(self.config.intrinsics.width, self.config.intrinsics.height)
    }

    /// The nearest hit of the ray from `o` along unit `d` (task frame).
    fn cast(&self, scene: &HoleScene, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<Hit> {
        let w = &scene.workpiece;
        let a = Vector3::new(scene.axis.x, scene.axis.y, 0.0);
        let m = Vector3::new(scene.mouth.x, scene.mouth.y, 0.0);
        let (r_top, r_bottom) = (0.5 * w.hole_top_diameter_m, 0.5 * w.hole_bottom_diameter_m);
        let depth = w.hole_depth_m;
        let k = (r_top - r_bottom) / depth;
        let rel = o - m;
        let (s0, sd) = (a.dot(&rel), a.dot(d));
        let (q0, qd) = (rel - a * s0, d - a * sd);
        let mut best = None;
        // The face (s = 0) outside the mouth, and the floor (s = depth) inside the bottom.
        // From in front of the face (`s0 < 0`), the wall and the floor are reached only
        // through the mouth: a ray crossing the face's plane outside it meets neither.
        let mut through_mouth = s0 >= 0.0;
        if sd.abs() > 1e-12 {
            let t = -s0 / sd;
            let r = (q0 + qd * t).norm();
            if r >= r_top {
                if r <= self.config.face_radius_m {
                    best = nearer(best, t, Surface::Face, -a);
                }
            } else if t > 0.0 {
                through_mouth = true;
            }
        }
        if through_mouth {
            if sd.abs() > 1e-12 {
                let t = (depth - s0) / sd;
                if (q0 + qd * t).norm() <= r_bottom {
                    best = nearer(best, t, Surface::Floor, -a);
                }
            }
            // The wall: |q| = r_top - k s for 0 <= s <= depth.
            let (ra, rb) = (r_top - k * s0, -k * sd);
            let qa = qd.dot(&qd) - rb * rb;
            let qb = 2.0 * (q0.dot(&qd) - ra * rb);
            let qc = q0.dot(&q0) - ra * ra;
            for t in roots(qa, qb, qc).into_iter().flatten() {
                let s = s0 + sd * t;
                if (0.0..=depth).contains(&s) {
                    let q = q0 + qd * t;
                    // The wall faces the axis: its normal points inwards and up the hole.
                    let n = (-q.normalize() - a * k).normalize();
                    best = nearer(best, t, Surface::Wall, n);
                }
            }
        }
        // The tool: a cylinder along +x behind its tip, closed at both ends.
        if let Some(tip) = scene.tool_tip {
            let r = 0.5 * w.tool_tip_diameter_m;
            let e = Vector3::x();
            let tip = Vector3::new(tip.x, tip.y, 0.0);
            let rel = o - tip;
            let (u0, ud) = (e.dot(&rel), e.dot(d));
            let (p0, pd) = (rel - e * u0, d - e * ud);
            let len = self.config.tool_length_m;
            for t in roots(pd.dot(&pd), 2.0 * p0.dot(&pd), p0.dot(&p0) - r * r)
                .into_iter()
                .flatten()
            {
                let u = u0 + ud * t;
                if (-len..=0.0).contains(&u) {
                    best = nearer(best, t, Surface::Tool, (p0 + pd * t).normalize());
                }
            }
            if ud.abs() > 1e-12 {
                for (u, n) in [(0.0, e), (-len, -e)] {
                    let t = (u - u0) / ud;
                    if (p0 + pd * t).norm() <= r {
                        best = nearer(best, t, Surface::Tool, n);
                    }
                }
            }
        }
        best
    }

    /// Renders `scene` into `image` (its buffers reused: nothing allocated), drawing the
    /// noise and the flying pixels from `rng`.
    ///
    /// # Errors
    /// [`PlantError::InvalidConfig`] for an image of another size than the camera's, a
    /// scene whose axis is not a unit vector or whose positions are not finite.
    pub fn render(
        &self,
        scene: &HoleScene,
        rng: &mut impl Rng,
        image: &mut DepthImage,
    ) -> Result<()> {
        let i = &self.config.intrinsics;
        if image.width != i.width || image.height != i.height {
            return Err(PlantError::InvalidConfig {
                field: "depth image width".into(),
                value: f64::from(image.width),
                requirement: "the camera's image size",
            });
        }
        let norm = scene.axis.norm();
        if norm.is_nan() || (norm - 1.0).abs() >= 1e-9 {
            return Err(PlantError::InvalidConfig {
                field: "scene.axis".into(),
                value: norm,
                requirement: "a unit vector",
            });
        }
        let finite = scene.mouth.iter().all(|x| x.is_finite())
            && scene
                .tool_tip
                .is_none_or(|t| t.iter().all(|x| x.is_finite()));
        if !finite {
            return Err(PlantError::InvalidConfig {
                field: "scene".into(),
                value: f64::NAN,
                requirement: "finite positions",
            });
        }
        let pose = &self.config.camera_in_task;
        let o = pose.translation();
        let rotation = pose.rotation().to_rotation_matrix();
        let n = &self.config.noise;
        let cos_max = n.max_incidence_rad.cos();
        for v in 0..i.height {
            for u in 0..i.width {
                let k = (v * i.width + u) as usize;
                let ray_c = i.ray(u, v);
                let d = rotation * ray_c.normalize();
                let (depth, surface) = match self.cast(scene, &o, &d) {
                    Some(h) => {
                        // Depth along the optical axis: t times the ray's z in the camera frame.
                        let z = h.t / ray_c.norm();
                        let seen = z >= n.min_range_m
                            && z <= n.max_range_m
                            && h.normal.dot(&d).abs() >= cos_max;
                        let noisy = if n.sigma_at_1m_m > 0.0 {
                            let e: f64 = StandardNormal.sample(rng);
                            z + e * n.sigma_at_1m_m * z * z
                        } else {
                            z
                        };
                        (if seen { noisy as f32 } else { f32::NAN }, h.surface)
                    }
                    None => (f32::NAN, Surface::None),
                };
                image.depth_m[k] = depth;
                image.truth[k] = surface;
            }
        }
        if n.flying_pixel_probability > 0.0 {
            self.fly(image, rng);
        }
        Ok(())
    }

    /// Flying pixels: a pixel beside a depth edge (a 4-neighbour more than `edge_jump_m`
    /// farther, in the depths before this pass) reads, with the configured chance, a depth
    /// drawn between its own and that neighbour's.
    fn fly(&self, image: &mut DepthImage, rng: &mut impl Rng) {
        let n = &self.config.noise;
        let (w, h) = (image.width as usize, image.height as usize);
        image.before_flying.copy_from_slice(&image.depth_m);
        for v in 0..h {
            for u in 0..w {
                let k = v * w + u;
                let here = image.before_flying[k];
                if !here.is_finite() {
                    continue;
                }
                let far = [
                    (u > 0).then(|| k - 1),
                    (u + 1 < w).then(|| k + 1),
                    (v > 0).then(|| k - w),
                    (v + 1 < h).then(|| k + w),
                ]
                .into_iter()
                .flatten()
                .map(|j| image.before_flying[j])
                .filter(|d| d.is_finite() && f64::from(*d - here) > n.edge_jump_m)
                .fold(f32::NAN, f32::max);
                if far.is_finite() && rng.random::<f64>() < n.flying_pixel_probability {
                    let mix: f32 = rng.random();
                    image.depth_m[k] = here + mix * (far - here);
                }
            }
        }
    }
}

/// The real roots of `a t^2 + b t + c` (one for a linear equation; none for a degenerate
/// or complex one).
fn roots(a: f64, b: f64, c: f64) -> [Option<f64>; 2] {
    if a.abs() < 1e-15 {
        return [(b.abs() > 1e-15).then(|| -c / b), None];
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return [None, None];
    }
    // The stable form: no cancellation between -b and the root.
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let (t1, t2) = (q / a, if q != 0.0 { c / q } else { -b / (2.0 * a) });
    [Some(t1), Some(t2)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_are_the_quadratic_s_and_stable() {
        let [a, b] = roots(1.0, -3.0, 2.0);
        let mut r = [a.unwrap(), b.unwrap()];
        r.sort_by(f64::total_cmp);
        assert_eq!(r, [1.0, 2.0]);
        assert_eq!(roots(1.0, 0.0, 1.0), [None, None]);
        assert_eq!(roots(0.0, 2.0, -4.0), [Some(2.0), None]);
        // A root near zero beside a large one, without cancellation.
        let [a, b] = roots(1.0, -1e8, 1.0);
        let small = a.unwrap().min(b.unwrap());
        assert!((small - 1e-8).abs() < 1e-20, "{small}");
    }
}
