//! The pipeline of the crate's docs: points, the face, the rim, the cone and the floor, the
//! features and their covariance.

use msp_types::{FeatureVector, HoleShape, Intrinsics, RigidTransform};
use nalgebra::{Matrix6, SMatrix, SVector, Vector2, Vector3};

use crate::fit::{Cone, ConePoint, Plane, SplitMix, fit_cone, plane_ransac};

/// One depth image, row by row, m; NaN (or any value that is not finite and positive) where
/// nothing was read.
#[derive(Debug, Clone, Copy)]
pub struct DepthView<'a> {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// The depths.
    pub depth_m: &'a [f32],
}

/// The robot's own tool, where its kinematics put it: its points are masked out of the
/// image (they are not the hole's, even inside it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolMask {
    /// The tip's centre, task frame, m.
    pub tip: Vector2<f64>,
    /// The tool's radius, m.
    pub radius_m: f64,
    /// Its length behind the tip, along the task frame's `-x` (the insertion axis), m.
    pub length_m: f64,
    /// Points this close to it are masked too, m.
    pub margin_m: f64,
}

impl ToolMask {
    /// Whether task-frame point `p` belongs to the tool.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        let rel = p - Vector3::new(self.tip.x, self.tip.y, 0.0);
        let u = rel.x;
        u >= -self.length_m - self.margin_m
            && u <= self.margin_m
            && rel.y.hypot(rel.z) <= self.radius_m + self.margin_m
    }
}

/// The extractor's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExtractConfig {
    /// The region of interest: points this close to the expected mouth, m.
    pub roi_radius_m: f64,
    /// A point within this of the face's plane is on it, m.
    pub plane_tolerance_m: f64,
    /// RANSAC's samples for the face.
    pub ransac_iterations: u32,
    /// A point this far behind the face is inside the hole, m.
    pub inside_m: f64,
    /// The floor's points lie within this of its deepest cluster, m.
    pub floor_band_m: f64,
    /// The tool tip's radius, m (the features are the tip centre's reachable region).
    pub tool_tip_radius_m: f64,
    /// The fewest points of the face, the rim, the wall and the floor.
    pub min_points: [usize; 4],
    /// The rim's points must surround the fitted centre: no gap between them wider than
    /// this, rad (a hole half hidden by the tool leaves a wider one).
    pub max_rim_gap_rad: f64,
    /// A factor on the fit's covariance for what it does not model (the rim's pixel
    /// quantization, correlated along the rim; the flying pixels): 1 is the fit's own.
    /// The default, 5, was calibrated on rendered images of workpiece 1 (the Kinect v2-like
    /// camera at 0.5 m, seeds 0 to 19: the normalised errors' spread was 2.23 with 1); a
    /// real camera calibrates its own.
    pub covariance_scale: f64,
    /// A floor on the covariance, m: `floor_std_m^2 I` is added to it. The six features of
    /// a symmetric truncated cone span five dimensions, so the fit's own covariance is
    /// singular; the floor makes it a covariance a likelihood can invert (it must be
    /// positive). The default, 0.02 mm, was chosen on the calibration seeds 0 to 19: the
    /// joint normalised error `e^T Sigma^-1 e` then averaged 3.4 at 0.5 m and 4.7 at 0.8 m
    /// there, and 4.04 and 5.66 on the test seeds from 100 (5 for five calibrated
    /// dimensions).
    pub floor_std_m: f64,
    /// RANSAC's seed.
    pub seed: u64,
}

impl Default for ExtractConfig {
    /// For workpiece 1 and tool 1 at about 0.5 m: a 100 mm region (the floor lies 82 mm from
    /// the mouth's centre at its edge), 3 mm plane tolerance, 256
    /// RANSAC samples, 4 mm inside the hole, a 3 mm floor band, a 10 mm tip radius; at least
    /// 500 face, 20 rim, 30 wall and 5 floor points; the covariance's scale 5 and floor
    /// 0.02 mm.
    fn default() -> Self {
        Self {
            roi_radius_m: 0.1,
            plane_tolerance_m: 0.003,
            ransac_iterations: 256,
            inside_m: 0.004,
            floor_band_m: 0.003,
            tool_tip_radius_m: 0.01,
            min_points: [500, 20, 30, 5],
            max_rim_gap_rad: core::f64::consts::PI,
            covariance_scale: 5.0,
            floor_std_m: 2e-5,
            seed: 0,
        }
    }
}

impl ExtractConfig {
    /// Checks every field: distances, the scale and the floor finite and positive, the
    /// iterations and the least points at least 1, the rim gap in `(0, 2 pi]`.
    ///
    /// # Errors
    /// [`ExtractError::Config`] naming the first bad field.
    pub fn validate(&self) -> Result<(), ExtractError> {
        let bad = |field: &'static str, value: f64, rule: &'static str| {
            Err(ExtractError::Config { field, value, rule })
        };
        for (field, value) in [
            ("roi_radius_m", self.roi_radius_m),
            ("plane_tolerance_m", self.plane_tolerance_m),
            ("inside_m", self.inside_m),
            ("floor_band_m", self.floor_band_m),
            ("tool_tip_radius_m", self.tool_tip_radius_m),
            ("covariance_scale", self.covariance_scale),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return bad(field, value, "finite and positive");
            }
        }
        if !(self.floor_std_m.is_finite() && self.floor_std_m > 0.0) {
            return bad(
                "floor_std_m",
                self.floor_std_m,
                "finite and positive (without it the covariance is singular)",
            );
        }
        if !(self.max_rim_gap_rad > 0.0 && self.max_rim_gap_rad <= core::f64::consts::TAU) {
            return bad("max_rim_gap_rad", self.max_rim_gap_rad, "in (0, 2 pi]");
        }
        if self.ransac_iterations == 0 {
            return bad("ransac_iterations", 0.0, "at least 1");
        }
        for (field, value) in [
            "min_points[face]",
            "min_points[rim]",
            "min_points[wall]",
            "min_points[floor]",
        ]
        .into_iter()
        .zip(self.min_points)
        {
            if value == 0 {
                return bad(field, 0.0, "at least 1");
            }
        }
        Ok(())
    }
}

/// Why an image gives no features.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExtractError {
    /// A setting of the [`ExtractConfig`] out of its range.
    #[error("extract config: {field} = {value} must be {rule}")]
    Config {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        rule: &'static str,
    },
    /// The image's buffer does not have `width * height` depths.
    #[error("the depth image has {got} depths for {width} x {height} pixels")]
    Size {
        /// The buffer's length.
        got: usize,
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// The expected mouth projects outside the image, or behind the camera.
    #[error("the expected mouth is out of view")]
    OutOfView,
    /// Too few points of a surface: the hole is occluded, out of view or not there.
    #[error("no hole visible: {found} {surface} points, {needed} needed")]
    TooFewPoints {
        /// `face`, `rim`, `wall` or `floor`.
        surface: &'static str,
        /// How many were found.
        found: usize,
        /// How many are needed.
        needed: usize,
    },
    /// The rim's points leave a wide gap around the mouth: something hides part of it.
    #[error("no hole visible: the rim is hidden over {gap_deg:.0} degrees")]
    Occluded {
        /// The widest gap between the rim's points around the fitted centre, degrees.
        gap_deg: f64,
    },
    /// The rim found is not a hole's: the face continues inside it (the outline of the tool
    /// in front of the hole, say).
    #[error("no hole visible: {face_inside} face points inside the rim found")]
    NotAHole {
        /// Face points inside the fitted mouth.
        face_inside: usize,
    },
    /// A fit that did not converge, or a shape no hole has.
    #[error("the fit of the {what} failed: {reason}")]
    Fit {
        /// Which fit.
        what: &'static str,
        /// Why.
        reason: String,
    },
}

impl ExtractError {
    /// Whether the image shows no hole (occluded, out of view, too few points, not a hole):
    /// the answer to expect while the tool covers the hole, unlike a broken input or fit.
    pub fn no_hole_visible(&self) -> bool {
        matches!(
            self,
            ExtractError::OutOfView
                | ExtractError::TooFewPoints { .. }
                | ExtractError::Occluded { .. }
                | ExtractError::NotAHole { .. }
        )
    }
}

/// The features of one image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extraction {
    /// `A`, `B`, `C` in the task frame (`[A_x, A_y, B_x, B_y, C_x, C_y]`), m.
    pub features: FeatureVector,
    /// Their covariance, propagated from the fit's, scaled and floored
    /// ([`ExtractConfig::covariance_scale`], [`ExtractConfig::floor_std_m`]), m^2.
    pub covariance: Matrix6<f64>,
    /// The mouth's centre in the task frame, m.
    pub mouth: Vector2<f64>,
    /// The hole's axis in the task frame (unit).
    pub axis: Vector2<f64>,
    /// The fitted shape.
    pub shape: HoleShape,
    /// Points used: face, rim, wall, floor.
    pub points: [usize; 4],
    /// The cone fit's residual RMS, m.
    pub rms_m: f64,
}

/// The extractor, with its buffers (reused from image to image).
#[derive(Debug, Clone)]
pub struct Extractor {
    config: ExtractConfig,
    points: Vec<Vector3<f64>>,
    pixel_of: Vec<u32>,
    index: Vec<u32>,
    cone: Vec<ConePoint>,
    floor: Vec<(f64, Vector2<f64>)>,
    tool_px: Vec<bool>,
    scratch: Vec<f64>,
}

/// A pixel without a point.
const NONE: u32 = u32::MAX;

impl Extractor {
    /// An extractor with `config`.
    pub fn new(config: ExtractConfig) -> Self {
        Self {
            config,
            points: Vec::new(),
            pixel_of: Vec::new(),
            index: Vec::new(),
            cone: Vec::new(),
            floor: Vec::new(),
            tool_px: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// The config.
    pub fn config(&self) -> &ExtractConfig {
        &self.config
    }

    /// The features of `image` seen by a camera with `intrinsics` at `camera_in_task`, the
    /// mouth expected near `mouth_prior` (task frame). With the tool possibly in view, use
    /// [`Extractor::extract_masked`]: a tool inside the hole is otherwise taken for its wall.
    ///
    /// # Errors
    /// [`ExtractError`]: an invalid config, a buffer of the wrong size, the mouth out of
    /// view, too few points of a surface, a fit that fails.
    pub fn extract(
        &mut self,
        image: &DepthView<'_>,
        intrinsics: &Intrinsics,
        camera_in_task: &RigidTransform,
        mouth_prior: &Vector2<f64>,
    ) -> Result<Extraction, ExtractError> {
        self.extract_masked(image, intrinsics, camera_in_task, mouth_prior, None)
    }

    /// [`Extractor::extract`] with the robot's tool masked out of the image.
    ///
    /// # Errors
    /// As [`Extractor::extract`].
    pub fn extract_masked(
        &mut self,
        image: &DepthView<'_>,
        intrinsics: &Intrinsics,
        camera_in_task: &RigidTransform,
        mouth_prior: &Vector2<f64>,
        tool: Option<&ToolMask>,
    ) -> Result<Extraction, ExtractError> {
        self.config.validate()?;
        let masked = |p: &Vector3<f64>| tool.is_some_and(|t| t.contains(p));
        let (w, h) = (image.width, image.height);
        let n = w as usize * h as usize;
        if image.depth_m.len() != n {
            return Err(ExtractError::Size {
                got: image.depth_m.len(),
                width: w,
                height: h,
            });
        }
        let c = &self.config;
        let prior = Vector3::new(mouth_prior.x, mouth_prior.y, 0.0);
        let in_camera = camera_in_task.inverse().transform_point(&prior);
        match intrinsics.project(&in_camera) {
            Some((u, v)) if u >= 0.0 && v >= 0.0 && u < f64::from(w) && v < f64::from(h) => {}
            _ => return Err(ExtractError::OutOfView),
        }
        // 1. Points in the region of interest, and which pixel holds which. With the tool
        // masked, its pixels and those within two pixels of them (the flying pixels between
        // the tool and what lies behind it) are left out.
        let point = |u: u32, v: u32| -> Option<Vector3<f64>> {
            let z = f64::from(image.depth_m[(v * w + u) as usize]);
            (z.is_finite() && z > 0.0)
                .then(|| camera_in_task.transform_point(&intrinsics.back_project(u, v, z)))
        };
        self.tool_px.clear();
        self.tool_px.resize(n, false);
        if tool.is_some() {
            for v in 0..h {
                for u in 0..w {
                    if point(u, v).is_some_and(|p| masked(&p)) {
                        let (u0, v0) = (u.saturating_sub(2), v.saturating_sub(2));
                        for vv in v0..(v + 3).min(h) {
                            for uu in u0..(u + 3).min(w) {
                                self.tool_px[(vv * w + uu) as usize] = true;
                            }
                        }
                    }
                }
            }
        }
        self.points.clear();
        self.pixel_of.clear();
        self.index.clear();
        self.index.resize(n, NONE);
        for v in 0..h {
            for u in 0..w {
                let k = (v * w + u) as usize;
                if self.tool_px[k] {
                    continue;
                }
                let Some(p) = point(u, v) else { continue };
                if (p - prior).norm() <= c.roi_radius_m {
                    self.index[k] = self.points.len() as u32;
                    self.points.push(p);
                    self.pixel_of.push(k as u32);
                }
            }
        }
        let need = |surface, found: usize, needed: usize| {
            if found < needed {
                Err(ExtractError::TooFewPoints {
                    surface,
                    found,
                    needed,
                })
            } else {
                Ok(())
            }
        };
        need("face", self.points.len(), c.min_points[0])?;
        // 2. The face; its normal towards the camera.
        let mut rng = SplitMix::new(c.seed);
        let (mut face, inliers) = plane_ransac(
            &self.points,
            c.plane_tolerance_m,
            c.ransac_iterations,
            &mut rng,
        )
        .ok_or_else(|| ExtractError::Fit {
            what: "face",
            reason: "degenerate points".into(),
        })?;
        need("face", inliers, c.min_points[0])?;
        let eye = camera_in_task.translation();
        if face.distance(&eye) < 0.0 {
            face = Plane {
                normal: -face.normal,
                offset: -face.offset,
            };
        }
        let axis3 = -face.normal;
        // The face's in-plane basis, and its point nearest the prior mouth.
        let e1 = axis3
            .cross(&Vector3::z())
            .try_normalize(1e-9)
            .unwrap_or_else(|| axis3.cross(&Vector3::x()).normalize());
        let e2 = axis3.cross(&e1);
        let origin = prior - face.normal * face.distance(&prior);
        let in_plane = |p: &Vector3<f64>| {
            let d = p - origin;
            (Vector2::new(e1.dot(&d), e2.dot(&d)), axis3.dot(&d))
        };
        // 3. The rim: face pixels beside pixels inside the hole.
        self.cone.clear();
        let mut rim = 0;
        for (i, p) in self.points.iter().enumerate() {
            if face.distance(p).abs() >= c.plane_tolerance_m {
                continue;
            }
            let k = self.pixel_of[i] as usize;
            let (u, v) = ((k % w as usize) as u32, (k / w as usize) as u32);
            let neighbours = [
                (u > 0).then(|| k - 1),
                (u + 1 < w).then(|| k + 1),
                (v > 0).then(|| k - w as usize),
                (v + 1 < h).then(|| k + w as usize),
            ];
            for j in neighbours.into_iter().flatten() {
                // Beside a point inside the hole, or a pixel read nothing (inside the region
                // of interest the face is seen square enough to be read: a pixel lost there
                // saw the hole's wall at grazing incidence).
                let jp = self.index[j];
                let read = |k: usize| image.depth_m[k].is_finite() && image.depth_m[k] > 0.0;
                // A lost pixel beside something in front of the face is the outline of that
                // thing (the tool, seen at grazing incidence), not the hole.
                // (Read from the image itself: the tool may lie outside the region.)
                let in_front = |k: usize| {
                    read(k) && {
                        let (ku, kv) = ((k % w as usize) as u32, (k / w as usize) as u32);
                        let z = f64::from(image.depth_m[k]);
                        let p = camera_in_task.transform_point(&intrinsics.back_project(ku, kv, z));
                        face.distance(&p) > c.inside_m || self.tool_px[k]
                    }
                };
                let lost = !read(j) && {
                    let (ju, jv) = (j % w as usize, j / w as usize);
                    let mut near_front = false;
                    for dv in -5i64..=5 {
                        for du in -5i64..=5 {
                            let (nu, nv) = (ju as i64 + du, jv as i64 + dv);
                            if nu >= 0 && nv >= 0 && nu < i64::from(w) && nv < i64::from(h) {
                                near_front |= in_front(nv as usize * w as usize + nu as usize);
                            }
                        }
                    }
                    !near_front
                };
                let inside = jp != NONE && -face.distance(&self.points[jp as usize]) >= c.inside_m;
                if !(inside || lost) {
                    continue;
                }
                // The other pixel's ray, where it crosses the face's plane.
                let (ju, jv) = ((j % w as usize) as u32, (j / w as usize) as u32);
                let ray = camera_in_task.rotate_vector(&intrinsics.ray(ju, jv));
                let t = -face.distance(&eye) / face.normal.dot(&ray);
                let crossing = eye + ray * t;
                // The hole lies inwards of its rim, towards the expected mouth: an edge with
                // the unread side outwards is the face's own border.
                if in_plane(&crossing).0.norm() >= in_plane(p).0.norm() {
                    continue;
                }
                let edge = (p + crossing) * 0.5;
                let (q, _) = in_plane(&edge);
                self.cone.push(ConePoint { q, s: 0.0 });
                rim += 1;
                break;
            }
        }
        need("rim", rim, c.min_points[1])?;
        // 4. The floor: the deepest cluster behind the face.
        self.floor.clear();
        for p in &self.points {
            let (q, s) = in_plane(p);
            if s > c.inside_m {
                self.floor.push((s, q));
            }
        }
        self.floor.sort_by(|a, b| a.0.total_cmp(&b.0));
        let deepest = match self.floor.len() {
            0 => 0.0,
            m => self.floor[(m * 99 / 100).min(m - 1)].0,
        };
        let floor_from = self
            .floor
            .partition_point(|(s, _)| *s < deepest - c.floor_band_m);
        let floor_count = self.floor.len() - floor_from;
        need("floor", floor_count, c.min_points[3])?;
        let s_floor = self.floor[floor_from + floor_count / 2].0;
        let floor_var = {
            let band = || self.floor[floor_from..].iter().map(|(s, _)| *s);
            let m = band().sum::<f64>() / floor_count as f64;
            band().map(|s| (s - m).powi(2)).sum::<f64>()
                / (floor_count.max(2) - 1) as f64
                / floor_count as f64
        };
        // The wall: inside the hole, above the floor's band.
        let mut wall = 0;
        for p in &self.points {
            let (q, s) = in_plane(p);
            if s > c.inside_m && s < s_floor - c.floor_band_m {
                self.cone.push(ConePoint { q, s });
                wall += 1;
            }
        }
        need("wall", wall, c.min_points[2])?;
        // The rim's median radius starts the fit (the scratch buffer reused: nothing is
        // allocated per image once the buffers have grown).
        self.scratch.clear();
        self.scratch
            .extend(self.cone[..rim].iter().map(|p| p.q.norm()));
        self.scratch.sort_by(f64::total_cmp);
        let rim_radius = self.scratch[self.scratch.len() / 2];
        let fit = fit_cone(
            &self.cone,
            Cone {
                centre: Vector2::zeros(),
                r_top: rim_radius,
                k: 0.1,
            },
        )
        .ok_or_else(|| ExtractError::Fit {
            what: "cone",
            reason: "Levenberg-Marquardt did not converge".into(),
        })?;
        // The rim must surround the fitted centre.
        self.scratch.clear();
        self.scratch.extend(self.cone[..rim].iter().map(|p| {
            let d = p.q - fit.cone.centre;
            d.y.atan2(d.x)
        }));
        self.scratch.sort_by(f64::total_cmp);
        let angles = &self.scratch;
        let gap = angles.windows(2).map(|w| w[1] - w[0]).fold(
            angles[0] + core::f64::consts::TAU - angles[angles.len() - 1],
            f64::max,
        );
        if gap > c.max_rim_gap_rad {
            return Err(ExtractError::Occluded {
                gap_deg: gap.to_degrees(),
            });
        }
        // No face inside the fitted mouth: a rim taken from something else (the outline of
        // the tool in front of the hole, say) gives a mouth that covers the face.
        let inner = (fit.cone.r_top - 2.0 * c.plane_tolerance_m).max(0.0);
        let face_inside = self
            .points
            .iter()
            .filter(|p| {
                face.distance(p).abs() < c.plane_tolerance_m
                    && (in_plane(p).0 - fit.cone.centre).norm() < inner
            })
            .count();
        if face_inside > rim / 4 {
            return Err(ExtractError::NotAHole { face_inside });
        }
        // The deepest points must be a floor: inside the cone at their depth, not its wall
        // (with the floor hidden, by the tool say, the deepest points seen are the wall's).
        let floor_inside = self.floor[floor_from..]
            .iter()
            .filter(|(s, q)| {
                (q - fit.cone.centre).norm() < fit.cone.r_top - fit.cone.k * s - c.plane_tolerance_m
            })
            .count();
        need("floor", floor_inside, c.min_points[3])?;
        if !(fit.cone.k > 0.0 && fit.cone.r_top > fit.cone.k * s_floor) {
            return Err(ExtractError::Fit {
                what: "cone",
                reason: format!(
                    "no hole narrows so: r_top {:.4} m, slope {:.4}, floor {:.4} m deep",
                    fit.cone.r_top, fit.cone.k, s_floor
                ),
            });
        }
        // 5. The features, and their covariance through the conversion's Jacobian. The
        // parameters: the cone's four, the floor's depth, and the face's offset along its
        // normal and its turn about the section plane's normal (the face fit's own
        // uncertainty: its inliers' spread over their count, and over their lateral extent).
        let (face_var, lateral_ss) = self
            .points
            .iter()
            .filter(|p| face.distance(p).abs() < c.plane_tolerance_m)
            .fold((0.0, 0.0), |(v, l), p| {
                let lat = e1.dot(&(p - origin));
                (v + face.distance(p).powi(2), l + lat * lat)
            });
        let face_var = face_var / inliers.max(1) as f64;
        let theta = SVector::<f64, 7>::from_column_slice(&[
            fit.cone.centre.x,
            fit.cone.centre.y,
            fit.cone.r_top,
            fit.cone.k,
            s_floor,
            0.0,
            0.0,
        ]);
        let r_tool = c.tool_tip_radius_m;
        let features_of = |t: &SVector<f64, 7>| -> Result<
            (FeatureVector, Vector2<f64>, Vector2<f64>, HoleShape),
            ExtractError,
        > {
            let turn = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), t[6]);
            let (a3, f1, f2) = (turn * axis3, turn * e1, turn * e2);
            let mouth3 = origin + a3 * t[5] + f1 * t[0] + f2 * t[1];
            let mouth = Vector2::new(mouth3.x, mouth3.y);
            let axis = Vector2::new(a3.x, a3.y)
                .try_normalize(1e-9)
                .ok_or_else(|| ExtractError::Fit {
                    what: "face",
                    reason: "the hole's axis is not in the section plane".into(),
                })?;
            let depth = t[4] - t[5];
            let shape = HoleShape {
                depth_m: depth,
                top_radius_m: t[2],
                bottom_radius_m: t[2] - t[3] * depth,
                tilt_rad: axis.y.atan2(axis.x),
                tool_tip_radius_m: r_tool,
            };
            let r = shape.reachable().map_err(|e| ExtractError::Fit {
                what: "shape",
                reason: e.to_string(),
            })?;
            let v = r.features.translated(&mouth).to_vector();
            Ok((v, mouth, axis, shape))
        };
        let (features, mouth, axis, shape) = features_of(&theta)?;
        let mut sigma = SMatrix::<f64, 7, 7>::zeros();
        sigma
            .fixed_view_mut::<4, 4>(0, 0)
            .copy_from(&fit.covariance);
        sigma[(4, 4)] = floor_var.max(1e-12);
        sigma[(5, 5)] = face_var / inliers.max(1) as f64;
        sigma[(6, 6)] = face_var / lateral_ss.max(1e-12);
        let mut jac = SMatrix::<f64, 6, 7>::zeros();
        for i in 0..7 {
            let step = 1e-7 * theta[i].abs().max(1e-3);
            let (mut up, mut down) = (theta, theta);
            up[i] += step;
            down[i] -= step;
            let (fu, ..) = features_of(&up)?;
            let (fd, ..) = features_of(&down)?;
            jac.set_column(i, &((fu - fd) / (2.0 * step)));
        }
        let covariance = jac * sigma * jac.transpose() * c.covariance_scale;
        let floor = c.floor_std_m * c.floor_std_m;
        Ok(Extraction {
            features,
            covariance: (covariance + covariance.transpose()) * 0.5
                + Matrix6::from_diagonal_element(floor),
            mouth,
            axis,
            shape,
            points: [inliers, rim, wall, floor_count],
            rms_m: fit.rms_m,
        })
    }
}
