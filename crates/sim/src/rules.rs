//! The stop rules of a passage, evaluated on the sampled trajectory.
//!
//! The neck occupies `x_in <= x <= x_out`: its entry face lies half a spacing in front of its
//! first plane of nodes, `x = entry - 1/2`, and its exit face at `entry + L - 1/2`.
//! The *front* is the largest x of any membrane node, the *rear* the smallest, the centre of mass
//! the mean node position and its velocity the mean node velocity (x component `v`).
//!
//! - **pass**: the capsule has been in the neck (front at or past the entry with the rear not yet
//!   past the exit) and its rear has left it, `rear > x_out`.
//! - **stuck**: the capsule has come to rest at the neck. With the front at or past the entry,
//!   the front has not advanced by `stuck_advance` (a fraction of a node) beyond the furthest
//!   position it had reached for `stuck_time` times the capsule's own time scale `R0 / v_free`,
//!   where `v_free`, the free-flow speed, is the largest `v` reached while the front was still in
//!   front of the neck (the speed of the free approach; if the capsule starts at the neck, the
//!   largest `v` so far). The window scales with 1/F like every time of the passage, so the rule
//!   calls a capsule stuck only when it moves slower than `stuck_advance / (stuck_time R0)`
//!   times its free speed — a fixed speed fraction of the free approach at every force.
//! - **undecided**: neither by `max_steps` (still creeping, or still approaching). Never counted
//!   as stuck.
//! - `v_min` is the smallest `v` while any part of the capsule is inside the neck
//!   (`front >= x_in` and `rear <= x_out`); the passage time runs from the first sample with the
//!   front at the entry to the first with the rear past the exit.

use serde::{Deserialize, Serialize};

/// Axial extent of the neck.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NeckSpan {
    pub x_in: f64,
    pub x_out: f64,
}

/// Which rule ended the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    Pass,
    Stuck,
    Unstable,
    /// Neither pass nor stuck by `max_steps`.
    #[serde(alias = "max-steps")]
    Undecided,
}

impl Outcome {
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Stuck => "stuck",
            Outcome::Unstable => "unstable",
            Outcome::Undecided => "undecided",
        }
    }
    /// The inverse of `name` (`max-steps`, the name of `undecided` in older results, included).
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "pass" => Outcome::Pass,
            "stuck" => Outcome::Stuck,
            "unstable" => Outcome::Unstable,
            "undecided" | "max-steps" => Outcome::Undecided,
            _ => return None,
        })
    }
}

/// Parameters of the rules.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rules {
    pub neck: Option<NeckSpan>,
    /// The capsule's reference radius R0.
    pub radius: f64,
    /// Advance of the front (nodes) that counts as moving on.
    pub stuck_advance: f64,
    /// The stuck window in units of R0 / v_free.
    pub stuck_time: f64,
}

impl Rules {
    /// The stuck window in steps for a free-flow speed.
    pub fn stuck_window(&self, v_free: f64) -> f64 {
        self.stuck_time * self.radius / v_free
    }
}

/// State of the rules along a trajectory (saved in checkpoints).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tracker {
    /// Free-approach speed so far.
    pub v_free: f64,
    /// Largest v seen at all (fallback for v_free).
    pub v_max: f64,
    pub approach_seen: bool,
    /// The furthest front position at the neck that counted as an advance, and its step.
    pub anchor: Option<(f64, u64)>,
    pub entry_step: Option<u64>,
    pub exit_step: Option<u64>,
    pub v_min: Option<f64>,
    pub v_min_step: Option<u64>,
}

impl Tracker {
    /// The free-flow speed the stuck rule compares with.
    pub fn free_speed(&self) -> f64 {
        if self.approach_seen {
            self.v_free
        } else {
            self.v_max
        }
    }

    /// Feeds one sample; returns the outcome if a rule fired, with a description of it.
    pub fn update(
        &mut self,
        rules: &Rules,
        step: u64,
        front: f64,
        rear: f64,
        v: f64,
    ) -> Option<(Outcome, String)> {
        let neck = rules.neck?;
        self.v_max = self.v_max.max(v);
        if front < neck.x_in {
            self.approach_seen = true;
            self.v_free = self.v_free.max(v);
            self.anchor = None;
            return None;
        }
        if self.entry_step.is_none() {
            self.entry_step = Some(step);
        }
        if rear <= neck.x_out && !matches!(self.v_min, Some(m) if m <= v) {
            self.v_min = Some(v);
            self.v_min_step = Some(step);
        }
        if rear > neck.x_out {
            // Only a capsule that was in the neck (v_min recorded) has passed it.
            self.v_min?;
            self.exit_step = Some(step);
            return Some((
                Outcome::Pass,
                format!("pass: rear x = {rear:.2} > neck exit {:.1}", neck.x_out),
            ));
        }
        let (x0, since) = match self.anchor {
            Some((x0, since)) if front < x0 + rules.stuck_advance => (x0, since),
            _ => {
                self.anchor = Some((front, step));
                return None;
            }
        };
        let vf = self.free_speed();
        if vf > 0.0 && (step - since) as f64 >= rules.stuck_window(vf) {
            return Some((
                Outcome::Stuck,
                format!(
                    "stuck: the front (x = {front:.2}, neck entry {:.1}) advanced less than {} node beyond x = {x0:.2} in {} steps = {} R0 / v_free (v_free {vf:.3e})",
                    neck.x_in,
                    rules.stuck_advance,
                    step - since,
                    rules.stuck_time,
                ),
            ));
        }
        None
    }

    /// Steps from entering to leaving the neck.
    pub fn passage_time(&self) -> Option<u64> {
        Some(self.exit_step? - self.entry_step?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// R0 = 8, window 10 R0 / v_free: 8000 steps at v_free = 0.01.
    const RULES: Rules = Rules {
        neck: Some(NeckSpan {
            x_in: 50.0,
            x_out: 100.0,
        }),
        radius: 8.0,
        stuck_advance: 0.2,
        stuck_time: 10.0,
    };

    /// Runs a synthetic trajectory given as the centre's speed per step at each centre position
    /// (capsule 16 long, sampled every 100 steps, `n` samples) through the rules.
    fn run(speed: impl Fn(f64) -> f64, n: usize) -> (Tracker, Option<(u64, Outcome)>) {
        let mut t = Tracker::default();
        let mut x = 20.0;
        for k in 0..n {
            let step = 100 * k as u64;
            let v = speed(x);
            if let Some((o, _)) = t.update(&RULES, step, x + 8.0, x - 8.0, v) {
                return (t, Some((step, o)));
            }
            x += 100.0 * v;
        }
        (t, None)
    }

    #[test]
    fn a_capsule_that_slows_down_in_the_neck_and_leaves_it_passes() {
        // Moves at 0.01 per step, slows to 0.001 inside, speeds up again.
        let (t, end) = run(
            |x| {
                if (45.0..90.0).contains(&x) {
                    0.001
                } else {
                    0.01
                }
            },
            10_000,
        );
        let (step, o) = end.unwrap();
        assert_eq!(o, Outcome::Pass);
        assert!((t.v_free - 0.01).abs() < 1e-15);
        assert!((t.v_min.unwrap() - 0.001).abs() < 1e-15);
        assert_eq!(t.exit_step, Some(step));
        assert!(t.passage_time().unwrap() > 0);
        assert!(t.entry_step.unwrap() < step);
    }

    #[test]
    fn a_slow_passer_near_threshold_is_not_called_stuck() {
        // At the entry it crawls at 0.4 % of its free speed for 40,000 steps (five windows),
        // then gets through: a fixed window of a few thousand steps at 5 % would call it stuck.
        let (_, end) = run(
            |x| {
                if (43.0..47.0).contains(&x) {
                    4e-5
                } else {
                    0.01
                }
            },
            10_000,
        );
        assert_eq!(end.map(|e| e.1), Some(Outcome::Pass));
    }

    #[test]
    fn a_dead_stop_at_the_entry_is_stuck_after_the_window() {
        // Approaches at 0.01, then stops with its front 2 nodes into the neck.
        let (t, end) = run(|x| if x + 8.0 < 52.0 { 0.01 } else { 1e-7 }, 1000);
        let (step, o) = end.unwrap();
        assert_eq!(o, Outcome::Stuck);
        let (_, since) = t.anchor.unwrap();
        // Fires at the first sample with the window (8000 steps) full.
        assert_eq!(step - since, 8000);
        assert!(t.exit_step.is_none());
    }

    #[test]
    fn a_creeping_capsule_is_stuck_or_undecided_by_its_speed() {
        // Creeping at 0.2 % of the free speed: 0.16 node per window, below the advance: stuck.
        let (_, end) = run(|x| if x + 8.0 < 52.0 { 0.01 } else { 2e-5 }, 5000);
        assert_eq!(end.map(|e| e.1), Some(Outcome::Stuck));
        // At 0.5 %: 0.4 node per window, it keeps moving; by the end of the trajectory it is
        // neither through nor at rest (the run would end undecided).
        let (t, end) = run(|x| if x + 8.0 < 52.0 { 0.01 } else { 5e-5 }, 5000);
        assert_eq!(end, None);
        assert!(t.entry_step.is_some());
    }

    #[test]
    fn the_window_scales_with_the_free_speed() {
        // Half the force: half the free speed, twice the window.
        let stop = |vf: f64| {
            let mut t = Tracker::default();
            let mut x = 20.0;
            for k in 0..100_000u64 {
                let v = if x + 8.0 < 52.0 { vf } else { 1e-9 };
                if let Some((o, _)) = t.update(&RULES, 100 * k, x + 8.0, x - 8.0, v) {
                    assert_eq!(o, Outcome::Stuck);
                    return 100 * k - t.anchor.unwrap().1;
                }
                x += 100.0 * v;
            }
            unreachable!()
        };
        assert_eq!(stop(0.01), 8000);
        assert_eq!(stop(0.005), 16_000);
    }

    #[test]
    fn slow_before_the_neck_or_a_brief_stall_is_not_stuck() {
        let mut t = Tracker::default();
        let mut end = None;
        for n in 0..200u64 {
            let (front, v) = match n {
                0..=20 => (30.0, 0.0),              // slow, but in front of the neck
                21..=30 => (20.0 + n as f64, 0.01), // approach
                31..=100 => (61.0, 1e-6),           // stall for 7000 steps
                _ => (61.0 + n as f64, 0.01),       // moves on
            };
            if let Some((o, _)) = t.update(&RULES, 100 * n, front, front - 16.0, v) {
                end = Some(o);
                break;
            }
        }
        assert_eq!(end, Some(Outcome::Pass));
    }

    #[test]
    fn a_capsule_that_never_was_in_the_neck_has_not_passed() {
        // Placed past the exit: rear beyond x_out from the first sample.
        let mut t = Tracker::default();
        for n in 0..100u64 {
            assert!(t.update(&RULES, 100 * n, 130.0, 114.0, 0.01).is_none());
        }
        assert!(t.exit_step.is_none());
    }

    #[test]
    fn no_neck_no_rule() {
        let rules = Rules {
            neck: None,
            ..RULES
        };
        let mut t = Tracker::default();
        assert!(t.update(&rules, 0, 1e9, 1e9, 0.0).is_none());
    }

    #[test]
    fn outcome_names_round_trip() {
        for o in [
            Outcome::Pass,
            Outcome::Stuck,
            Outcome::Unstable,
            Outcome::Undecided,
        ] {
            assert_eq!(Outcome::parse(o.name()), Some(o));
        }
        assert_eq!(Outcome::parse("max-steps"), Some(Outcome::Undecided));
    }
}
