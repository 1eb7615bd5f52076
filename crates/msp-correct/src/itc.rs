//! Inertia thinking correction (ITC) of the target position, equations (36)-(45).
//!
//! Axis 0 is the insertion depth (the end advances towards +axis 0), axis 1 lateral, wall
//! `AB` on the +lateral side. `b1` is the paper's `X_d,3` (element 3 of the feature vector).
//!
//! **Rule 1** ((36)-(37), garbled in print; the rule implemented here):
//! 1. *Hold.* "The end should gradually approach the target": the end-to-target distance along
//!    the insertion axis must not grow from one exploration to the next,
//!    `gamma = (b1^t - X_end,1^t) - (b1^{t-1} - X_end,1^{t-1}) <= 0`. If the end is advancing
//!    (its approach velocity `X_end_dot_1 >= advance_speed`, see
//!    [`crate::Observation::end_velocity`]), `gamma > 0` and the target went deeper than the
//!    previous one (`b1^t > b1^{t-1}`: it ran away from the end), the previous depth is kept:
//!    `b1^t = b1^{t-1}`. (36) as printed has `X_end,1^t` in both brackets, which collapses
//!    `gamma` to `b1^t - b1^{t-1}` and would block any deepening of the target while the end
//!    advances; the distance form needs the previous exploration's end position, which the
//!    [`crate::Corrector`] keeps. Without a previous target or end position there is no
//!    distance to compare and no hold. A target that did not go deeper is never held (keeping
//!    the previous, deeper one would move the target away).
//! 2. *Push.* If the previous exploration's decision was Unfinish and the end has reached the
//!    target (`b1^t - X_end,1 <= zeta`: the target at most `zeta` ahead of the end, or behind
//!    it), the target is pushed forward: `b1^t += push_forward`, unless the contact force
//!    already lies in `(F_preload, F_max)`. The push is the remedy for a tool at the target that
//!    has not built its preload (the paper: "reaches the target position but still has not
//!    completed the task"); with the preload already there, the Unfinish comes from the
//!    position evidence, and pushing the target deeper would only move it away from a seated
//!    tool (measured in the closed loop: the estimate held 1.1 mm past the seat).
//!
//! **Rule 2** ((38)-(39), with (39)'s branch conditions swapped back): after a collision with
//! a wall, `B` moves laterally away from it. With `d = b1^t - b1^{t-1}` (after rule 1):
//!
//! | wall | `d > 0` (deeper) | `d <= 0` (not deeper) |
//! | --- | --- | --- |
//! | `AB` | `b2 = anchor2 - tan(delta) d` (slides along `AB`) | `b2 = anchor2 - tan(delta) abs(d) - epsilon` (slides along `BC`) |
//! | `CB` | `b2 = anchor2 + tan(delta) d` (slides along `CB`) | `b2 = anchor2 + tan(delta) abs(d) + epsilon` (slides along `BA`) |
//!
//! `anchor2` is by default the MAC-corrected target's lateral coordinate
//! ([`SlideAnchor::Corrected`], the literal `P_cor,2^b` of (38)-(39), which by (32) is the
//! estimate's `B`). With [`SlideAnchor::Previous`] it is the previous target's lateral
//! coordinate (the "inertial position" of Fig. 11: the new `B` lies on the line through the
//! previous target along the named wall direction) unless the MAC target lies farther from
//! the collided wall, in which case the MAC target's is used. So in either anchor the new `B`
//! is never closer to the collided wall than the MAC target: the rule moves the target away
//! from the wall relative to what the estimator found, never back towards it. `delta` is the
//! angle of the wall slid along (with MAC both walls have `delta_cor`). The `epsilon` branch
//! is `d <= 0` for both walls, so `B` moves strictly away in every branch, including `d = 0`
//! (which rule 1's hold produces); (38) prints `d < 0` there, which would leave `B` in place
//! at `d = 0`.

use msp_types::nalgebra::Vector2;
use msp_types::{Decision, Wall};
use serde::{Deserialize, Serialize};

use crate::config::{CorrectorConfig, SlideAnchor};

/// What rule 1 reads: this exploration's MAC target depth and end, and the previous
/// exploration's corrected target depth and end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rule1Input {
    /// The MAC-corrected target depth `b1^t`, m.
    pub target_depth: f64,
    /// The previous exploration's corrected target depth `b1^{t-1}`, m, if any.
    pub previous_depth: Option<f64>,
    /// The end depth `X_end,1^t` at this exploration's contact, m.
    pub end_depth: f64,
    /// The end depth `X_end,1^{t-1}` at the previous exploration's contact, m, if any.
    pub previous_end_depth: Option<f64>,
    /// The end's approach velocity along the insertion axis `X_end_dot_1^t`, m/s (see
    /// [`crate::Observation::end_velocity`]).
    pub end_speed: f64,
    /// The previous exploration's decision.
    pub previous_decision: Option<Decision>,
    /// Whether the contact force of this exploration already lies in `(F_preload, F_max)`.
    pub preload_reached: bool,
}

/// What rule 1 did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rule1Trace {
    /// The end was advancing: `X_end_dot_1 >= advance_speed_m_s`.
    pub advancing: bool,
    /// `gamma = (b1^t - X_end,1^t) - (b1^{t-1} - X_end,1^{t-1})` of (36) before the hold: how
    /// much the end-to-target distance grew; `None` without a previous target or end position.
    pub gamma: Option<f64>,
    /// The hold fired: the previous depth was kept.
    pub held: bool,
    /// The end had reached the target: `b1 - X_end,1 <= zeta` (37).
    pub reached: bool,
    /// The push fired: the target was moved `push_forward_m` deeper.
    pub pushed: bool,
}

/// Rule 1 on the target depth. Returns the corrected `b1` and what fired.
pub fn rule1(input: &Rule1Input, config: &CorrectorConfig) -> (f64, Rule1Trace) {
    let advancing = input.end_speed >= config.advance_speed_m_s;
    let gamma = match (input.previous_depth, input.previous_end_depth) {
        (Some(b_prev), Some(x_prev)) => {
            Some((input.target_depth - input.end_depth) - (b_prev - x_prev))
        }
        _ => None,
    };
    let mut depth = input.target_depth;
    let mut held = false;
    if let (true, Some(previous), Some(g)) = (advancing, input.previous_depth, gamma)
        && g > 0.0
        && previous < depth
    {
        depth = previous;
        held = true;
    }
    let reached = depth - input.end_depth <= config.zeta_m;
    let pushed =
        reached && input.previous_decision == Some(Decision::Unfinish) && !input.preload_reached;
    if pushed {
        depth += config.push_forward_m;
    }
    (
        depth,
        Rule1Trace {
            advancing,
            gamma,
            held,
            reached,
            pushed,
        },
    )
}

/// Which branch of (38) / (39) rule 2 took.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Rule2Branch {
    /// The target went deeper (`d > 0`): slide along the collided wall, no margin.
    Deeper,
    /// The target did not go deeper (`d <= 0`): slide along the other wall, plus `epsilon`.
    NotDeeper,
}

/// What rule 2 did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rule2Trace {
    /// The collided wall.
    pub wall: Wall,
    /// The branch taken.
    pub branch: Rule2Branch,
    /// `d = b1^t - b1^{t-1}` (0 without a previous target).
    pub depth_change: f64,
    /// The wall whose direction `B` slid along.
    pub slide_along: Wall,
    /// The lateral coordinate the slide started from.
    pub anchor_lateral: f64,
    /// The slide started from the MAC target's lateral coordinate: always with
    /// [`SlideAnchor::Corrected`] or without a previous target; with
    /// [`SlideAnchor::Previous`] when the previous target lay closer to the collided wall than
    /// the MAC target.
    pub anchor_is_corrected: bool,
    /// The signed lateral move from the anchor: negative for `AB`, positive for `CB`.
    pub lateral_shift: f64,
}

/// Rule 2 ((38)-(39)) after a collision with `wall`: the new target `B` and what was done.
///
/// `target` is the target after rule 1 (its depth is kept; its lateral coordinate is the MAC
/// target's), `previous` the previous target `X_e^{t-1}` (without one, `d = 0` and the anchor
/// is `target`), `wall_angles` the angles `[AB, CB]` of the current triangle (both
/// `delta_cor` with MAC). The new `B` is never closer to `wall` than `target`.
pub fn rule2(
    target: Vector2<f64>,
    previous: Option<Vector2<f64>>,
    wall: Wall,
    wall_angles: [f64; 2],
    config: &CorrectorConfig,
) -> (Vector2<f64>, Rule2Trace) {
    // +1 when moving away from the wall means +lateral (wall CB), -1 for AB.
    let away = match wall {
        Wall::Ab => -1.0,
        Wall::Cb => 1.0,
    };
    let corrected = target[1];
    let (depth_change, anchor_lateral, anchor_is_corrected) = match previous {
        Some(p) => {
            let d = target[0] - p[0];
            match config.slide_anchor {
                SlideAnchor::Corrected => (d, corrected, true),
                // The previous target unless the MAC target is farther from the wall.
                SlideAnchor::Previous if away * (p[1] - corrected) >= 0.0 => (d, p[1], false),
                SlideAnchor::Previous => (d, corrected, true),
            }
        }
        None => (0.0, corrected, true),
    };
    let (branch, slide_along, margin) = if depth_change > 0.0 {
        (Rule2Branch::Deeper, wall, 0.0)
    } else {
        (Rule2Branch::NotDeeper, wall.opposite(), config.epsilon_m)
    };
    let angle = match slide_along {
        Wall::Ab => wall_angles[0],
        Wall::Cb => wall_angles[1],
    };
    let lateral_shift = away * (angle.tan() * depth_change.abs() + margin);
    (
        Vector2::new(target[0], anchor_lateral + lateral_shift),
        Rule2Trace {
            wall,
            branch,
            depth_change,
            slide_along,
            anchor_lateral,
            anchor_is_corrected,
            lateral_shift,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> CorrectorConfig {
        CorrectorConfig::default()
    }

    fn previous_cfg() -> CorrectorConfig {
        CorrectorConfig {
            slide_anchor: SlideAnchor::Previous,
            ..cfg()
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    /// Rule 1's input: target `b`, previous target `b_prev`, end `x`, previous end `x_prev`,
    /// approach speed `v`, previous decision `dec`.
    fn r1(
        b: f64,
        b_prev: Option<f64>,
        x: f64,
        x_prev: Option<f64>,
        v: f64,
        dec: Option<Decision>,
    ) -> Rule1Input {
        Rule1Input {
            target_depth: b,
            previous_depth: b_prev,
            end_depth: x,
            previous_end_depth: x_prev,
            end_speed: v,
            previous_decision: dec,
            preload_reached: false,
        }
    }

    // ---- Rule 1 ----

    #[test]
    fn rule1_holds_a_target_that_runs_away_from_an_advancing_end() {
        // Previous: target 80 mm, end 70 mm (10 mm apart). Now the end is at 71 mm,
        // approaching at 5 mm/s, and the estimate runs to 83 mm: 12 mm apart, gamma = +2 mm.
        let (d, t) = rule1(
            &r1(0.083, Some(0.080), 0.071, Some(0.070), 0.005, None),
            &cfg(),
        );
        assert!(t.advancing && t.held && !t.pushed && !t.reached);
        assert!(close(t.gamma.unwrap(), 0.002));
        assert_eq!(d, 0.080);
    }

    #[test]
    fn rule1_lets_the_target_deepen_while_the_distance_shrinks() {
        // The end advanced 5 mm (70 -> 75 mm), the target 3 mm (80 -> 83 mm): the distance
        // went from 10 mm to 8 mm, gamma = -2 mm <= 0, so the deeper target is accepted. (The
        // printed (36), gamma = b1^t - b1^{t-1} = +3 mm, would hold it at 80 mm.)
        let (d, t) = rule1(
            &r1(0.083, Some(0.080), 0.075, Some(0.070), 0.005, None),
            &cfg(),
        );
        assert!(t.advancing && !t.held);
        assert!(close(t.gamma.unwrap(), -0.002));
        assert_eq!(d, 0.083);
        // Equal advance of end and target (binary-exact numbers): the distance is unchanged,
        // gamma = 0, accepted.
        let (d, t) = rule1(
            &r1(0.125, Some(0.0625), 0.0625, Some(0.0), 0.005, None),
            &cfg(),
        );
        assert_eq!(t.gamma, Some(0.0));
        assert!(!t.held);
        assert_eq!(d, 0.125);
    }

    #[test]
    fn rule1_holds_nothing_when_the_target_did_not_move() {
        // The distance grew only because the end moved back (71 -> 69 mm at speed), the
        // target stayed at 80 mm: gamma = +1 mm, but there is no deeper target to hold back.
        let (d, t) = rule1(
            &r1(0.080, Some(0.080), 0.069, Some(0.070), 0.005, None),
            &cfg(),
        );
        assert!(t.advancing && t.gamma.unwrap() > 0.0);
        assert!(!t.held, "{t:?}");
        assert_eq!(d, 0.080);
    }

    #[test]
    fn rule1_accepts_a_nearer_target_or_a_resting_end() {
        // Shallower target with an advancing end: gamma = -3 mm, accepted.
        let (d, t) = rule1(
            &r1(0.078, Some(0.080), 0.071, Some(0.070), 0.005, None),
            &cfg(),
        );
        assert!(!t.held && t.gamma.unwrap() < 0.0);
        assert_eq!(d, 0.078);
        // The end backed off 3 mm and the target came 1 mm nearer: the distance grew
        // (gamma = +2 mm), but the target did not run away; keeping the deeper previous one
        // would move it away, so nothing is held.
        let (d, t) = rule1(
            &r1(0.079, Some(0.080), 0.067, Some(0.070), 0.005, None),
            &cfg(),
        );
        assert!(t.gamma.unwrap() > 0.0 && !t.held);
        assert_eq!(d, 0.079);
        // Deeper target, end approaching below 1 mm/s: not advancing, accepted.
        let (d, t) = rule1(
            &r1(0.083, Some(0.080), 0.071, Some(0.070), 0.0005, None),
            &cfg(),
        );
        assert!(!t.advancing && !t.held);
        assert_eq!(d, 0.083);
        // The printed X_end_dot >= 0 with advance_speed = 0: a resting end holds.
        let printed = CorrectorConfig {
            advance_speed_m_s: 0.0,
            ..cfg()
        };
        let (d, t) = rule1(
            &r1(0.083, Some(0.080), 0.071, Some(0.070), 0.0, None),
            &printed,
        );
        assert!(t.held);
        assert_eq!(d, 0.080);
        // No previous target, or no previous end position: no distance to compare.
        for (b_prev, x_prev) in [(None, Some(0.070)), (Some(0.080), None), (None, None)] {
            let (d, t) = rule1(&r1(0.083, b_prev, 0.071, x_prev, 0.005, None), &cfg());
            assert!(!t.held && t.gamma.is_none());
            assert_eq!(d, 0.083);
        }
    }

    #[test]
    fn rule1_pushes_a_reached_target_after_unfinish() {
        let unfinish = Some(Decision::Unfinish);
        // Target 80 mm, end at 79.5 mm: 0.5 mm ahead <= zeta = 1 mm; previous Unfinish:
        // pushed by 0.5 mm to 80.5 mm.
        let (d, t) = rule1(
            &r1(0.080, Some(0.080), 0.0795, Some(0.079), 0.0, unfinish),
            &cfg(),
        );
        assert!(t.reached && t.pushed && !t.held);
        assert!(close(d, 0.0805));
        // End past the target: reached too.
        let (d, t) = rule1(
            &r1(0.080, Some(0.080), 0.0815, Some(0.079), 0.0, unfinish),
            &cfg(),
        );
        assert!(t.pushed);
        assert!(close(d, 0.0805));
        // Previous decision Finish, or none: no push.
        for dec in [Some(Decision::Finish), None] {
            let (d, t) = rule1(&r1(0.080, Some(0.080), 0.0795, None, 0.0, dec), &cfg());
            assert!(t.reached && !t.pushed);
            assert_eq!(d, 0.080);
        }
        // End 2 mm short of the target: not reached.
        let (d, t) = rule1(&r1(0.080, Some(0.080), 0.078, None, 0.0, unfinish), &cfg());
        assert!(!t.reached && !t.pushed);
        assert_eq!(d, 0.080);
        // The preload already there: the Unfinish is the position's, no push.
        let input = Rule1Input {
            preload_reached: true,
            ..r1(0.080, Some(0.080), 0.0795, Some(0.079), 0.0, unfinish)
        };
        let (d, t) = rule1(&input, &cfg());
        assert!(t.reached && !t.pushed);
        assert_eq!(d, 0.080);
    }

    #[test]
    fn rule1_hold_then_push() {
        // End advancing from 79.4 to 79.6 mm, estimate runs from 80 to 84 mm: gamma = +3.8 mm,
        // held at 80 mm, which the end has reached; previous Unfinish: pushed to 80.5 mm.
        let (d, t) = rule1(
            &r1(
                0.084,
                Some(0.080),
                0.0796,
                Some(0.0794),
                0.01,
                Some(Decision::Unfinish),
            ),
            &cfg(),
        );
        assert!(t.held && t.reached && t.pushed);
        assert!(close(d, 0.0805));
    }

    // ---- Rule 2: every branch of (38) and (39), both anchors ----

    const DELTA: f64 = 0.12;
    const PREV: [f64; 2] = [0.080, 0.001];

    fn prev() -> Vector2<f64> {
        Vector2::new(PREV[0], PREV[1])
    }

    #[test]
    fn corrected_is_the_default_anchor() {
        assert_eq!(cfg().slide_anchor, SlideAnchor::Corrected);
    }

    #[test]
    fn rule2_ab_deeper_slides_along_ab_away_from_ab() {
        // (38), second branch: d = +2 mm, b2 = 1 mm - tan(0.12) * 2 mm (Previous anchor: the
        // MAC target at 3 mm is closer to AB than the previous one at 1 mm).
        let target = Vector2::new(0.082, 0.003);
        let (b, t) = rule2(
            target,
            Some(prev()),
            Wall::Ab,
            [DELTA, DELTA],
            &previous_cfg(),
        );
        assert_eq!(t.branch, Rule2Branch::Deeper);
        assert_eq!(t.slide_along, Wall::Ab);
        assert!(!t.anchor_is_corrected);
        assert_eq!(b[0], 0.082);
        assert!(close(b[1], 0.001 - DELTA.tan() * 0.002));
        assert!(b[1] < PREV[1], "away from AB (towards -lateral)");
        // The move from the previous target is along the AB direction (1, -tan delta).
        let m = b - prev();
        assert!(close(m[1] / m[0], -DELTA.tan()));
    }

    #[test]
    fn rule2_ab_shallower_slides_along_bc_away_from_ab_with_epsilon() {
        // (38), first branch: d = -2 mm, b2 = 1 mm + tan(0.12) * (-2 mm) - 0.2 mm.
        let target = Vector2::new(0.078, 0.003);
        let (b, t) = rule2(
            target,
            Some(prev()),
            Wall::Ab,
            [DELTA, DELTA],
            &previous_cfg(),
        );
        assert_eq!(t.branch, Rule2Branch::NotDeeper);
        assert_eq!(t.slide_along, Wall::Cb);
        assert!(close(b[1], 0.001 - DELTA.tan() * 0.002 - 0.0002));
        assert!(b[1] < PREV[1]);
        // Without epsilon, the move is along B -> C, i.e. (-1, -tan delta).
        let m = b - prev() + Vector2::new(0.0, 0.0002);
        assert!(m[0] < 0.0 && close(m[1] / m[0], DELTA.tan()));
    }

    #[test]
    fn rule2_cb_deeper_slides_along_cb_away_from_cb() {
        // (39) with conditions swapped back: d = +2 mm, b2 = 1 mm + tan(0.12) * 2 mm.
        let target = Vector2::new(0.082, -0.003);
        let (b, t) = rule2(
            target,
            Some(prev()),
            Wall::Cb,
            [DELTA, DELTA],
            &previous_cfg(),
        );
        assert_eq!(t.branch, Rule2Branch::Deeper);
        assert_eq!(t.slide_along, Wall::Cb);
        assert!(close(b[1], 0.001 + DELTA.tan() * 0.002));
        assert!(b[1] > PREV[1], "away from CB (towards +lateral)");
        let m = b - prev();
        assert!(close(m[1] / m[0], DELTA.tan()));
    }

    #[test]
    fn rule2_cb_shallower_slides_along_ba_away_from_cb_with_epsilon() {
        let target = Vector2::new(0.078, -0.003);
        let (b, t) = rule2(
            target,
            Some(prev()),
            Wall::Cb,
            [DELTA, DELTA],
            &previous_cfg(),
        );
        assert_eq!(t.branch, Rule2Branch::NotDeeper);
        assert_eq!(t.slide_along, Wall::Ab);
        assert!(close(b[1], 0.001 + DELTA.tan() * 0.002 + 0.0002));
        assert!(b[1] > PREV[1]);
        let m = b - prev() - Vector2::new(0.0, 0.0002);
        assert!(m[0] < 0.0 && close(m[1] / m[0], -DELTA.tan()));
    }

    #[test]
    fn rule2_as_printed_39_would_move_towards_cb() {
        // The erratum, checked: (39) as printed, branch "d <= 0": b2 = tan(delta) d + b2,
        // which for d = -2 mm moves towards -lateral, i.e. towards CB. Ours moves away.
        let d = -0.002;
        for c in [cfg(), previous_cfg()] {
            let target = Vector2::new(PREV[0] + d, PREV[1]);
            let printed = target[1] + DELTA.tan() * d;
            assert!(printed < target[1]);
            let (b, _) = rule2(target, Some(prev()), Wall::Cb, [DELTA, DELTA], &c);
            assert!(b[1] > target[1], "{:?}", c.slide_anchor);
        }
    }

    #[test]
    fn rule2_zero_depth_change_moves_by_epsilon_on_both_walls() {
        for c in [cfg(), previous_cfg()] {
            for (wall, sign) in [(Wall::Ab, -1.0), (Wall::Cb, 1.0)] {
                let (b, t) = rule2(prev(), Some(prev()), wall, [DELTA, DELTA], &c);
                assert_eq!(t.branch, Rule2Branch::NotDeeper);
                assert!(close(b[1], PREV[1] + sign * 0.0002), "{wall:?}");
                assert_eq!(b[0], PREV[0]);
            }
            // No previous target: d = 0, anchored at the target itself.
            let (b, t) = rule2(prev(), None, Wall::Cb, [DELTA, DELTA], &c);
            assert_eq!(t.depth_change, 0.0);
            assert!(t.anchor_is_corrected);
            assert!(close(b[1], PREV[1] + 0.0002));
        }
    }

    #[test]
    fn rule2_corrected_anchor_shifts_the_mac_target_in_every_branch() {
        let t2 = 0.0025;
        for (wall, d, expected) in [
            (Wall::Ab, 0.002, t2 - DELTA.tan() * 0.002),
            (Wall::Ab, -0.002, t2 - DELTA.tan() * 0.002 - 0.0002),
            (Wall::Cb, 0.002, t2 + DELTA.tan() * 0.002),
            (Wall::Cb, -0.002, t2 + DELTA.tan() * 0.002 + 0.0002),
        ] {
            let (b, tr) = rule2(
                Vector2::new(PREV[0] + d, t2),
                Some(prev()),
                wall,
                [DELTA, DELTA],
                &cfg(),
            );
            assert!(close(b[1], expected), "{wall:?} {d}");
            assert!(tr.anchor_is_corrected);
            match wall {
                Wall::Ab => assert!(b[1] < t2),
                Wall::Cb => assert!(b[1] > t2),
            }
        }
    }

    #[test]
    fn rule2_keeps_the_estimates_lateral_coordinate() {
        // The review's case: previous B2 = 0, a collision with AB, d = 0. Estimates at
        // B2 = -3 mm and +3 mm must not both end at -0.2 mm: by default each moves epsilon
        // away from AB from where the estimator put it.
        let previous = Vector2::new(0.080, 0.0);
        let (lo, _) = rule2(
            Vector2::new(0.080, -0.003),
            Some(previous),
            Wall::Ab,
            [DELTA, DELTA],
            &cfg(),
        );
        let (hi, _) = rule2(
            Vector2::new(0.080, 0.003),
            Some(previous),
            Wall::Ab,
            [DELTA, DELTA],
            &cfg(),
        );
        assert!(close(lo[1], -0.0032), "{lo:?}");
        assert!(close(hi[1], 0.0028), "{hi:?}");
    }

    #[test]
    fn rule2_previous_anchor_never_ends_closer_to_the_wall_than_the_mac_target() {
        // Previous B2 = 0. An AB collision with the MAC target at -3 mm (farther from AB than
        // the previous target): sliding from the previous target would put B at -0.2 mm,
        // 2.8 mm towards AB; the slide starts from the MAC target instead.
        let previous = Vector2::new(0.080, 0.0);
        let c = previous_cfg();
        for (wall, mac2, expected) in [(Wall::Ab, -0.003, -0.0032), (Wall::Cb, 0.003, 0.0032)] {
            let (b, t) = rule2(
                Vector2::new(0.080, mac2),
                Some(previous),
                wall,
                [DELTA, DELTA],
                &c,
            );
            assert!(t.anchor_is_corrected, "{wall:?}");
            assert!(close(b[1], expected), "{wall:?} {b:?}");
        }
        // Every branch, both walls, MAC targets on either side of the previous one: never
        // closer to the wall than the MAC target, and never closer than the previous target.
        for wall in [Wall::Ab, Wall::Cb] {
            for d in [-0.002, 0.0, 0.002] {
                for mac2 in [-0.003, -0.0001, 0.0, 0.0001, 0.003] {
                    let (b, _) = rule2(
                        Vector2::new(0.080 + d, mac2),
                        Some(previous),
                        wall,
                        [DELTA, DELTA],
                        &c,
                    );
                    match wall {
                        Wall::Ab => assert!(b[1] <= mac2 && b[1] <= 0.0, "{d} {mac2} {b:?}"),
                        Wall::Cb => assert!(b[1] >= mac2 && b[1] >= 0.0, "{d} {mac2} {b:?}"),
                    }
                }
            }
        }
    }

    #[test]
    fn rule2_previous_anchor_is_kept_when_the_mac_target_is_level_with_it() {
        // The MAC target exactly as far from the wall as the previous one: the previous
        // anchor (the tie goes to it, on either wall).
        let previous = Vector2::new(0.080, 0.001);
        for wall in [Wall::Ab, Wall::Cb] {
            let (_, t) = rule2(
                Vector2::new(0.082, 0.001),
                Some(previous),
                wall,
                [DELTA, DELTA],
                &previous_cfg(),
            );
            assert!(!t.anchor_is_corrected, "{wall:?}: {t:?}");
        }
    }

    #[test]
    fn rule2_uses_the_angle_of_the_wall_it_slides_along() {
        // Without MAC the walls may differ: AB 0.1 rad, CB 0.2 rad.
        let angles = [0.1, 0.2];
        for c in [cfg(), previous_cfg()] {
            let (b, _) = rule2(Vector2::new(0.082, 0.0), Some(prev()), Wall::Ab, angles, &c);
            assert!(close(b[1], -0.1f64.tan() * 0.002));
            let (b, _) = rule2(Vector2::new(0.078, 0.0), Some(prev()), Wall::Ab, angles, &c);
            assert!(close(b[1], -0.2f64.tan() * 0.002 - 0.0002));
        }
    }
}
