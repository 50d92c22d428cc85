//! Which points to run next: every grid point, or the probes of the boundary bisections.
//!
//! **Boundary mode.** Each value of the outer axis is a *line*; on it the critical value of the
//! bisected axis is bracketed by the largest value that is stuck, S, and the smallest above it
//! that passes, P (with `pass = "below"` the roles swap). A line's next probe depends only on its
//! own finished points (any point in points.jsonl with the same config, e.g. from an earlier grid
//! sweep, counts) and on the final brackets of its two *parents*, so a sweep that is stopped and
//! resumed probes exactly the same values:
//!
//! 1. with no pass point yet: the parents' pass-side guess, if any, else the pass end of the
//!    bracket (`to` for pass above); if that is stuck too, the line has no boundary (all stuck);
//! 2. with no stuck point yet: likewise the stuck-side guess, else the stuck end (all pass);
//! 3. otherwise, until `|P - S| <= rel_tol * min(|S|, |P|)` (or `<= 1` on an integer axis), the
//!    midpoint of S and P (geometric for a log axis).
//!
//! Seeding (`seed = true`): lines run in a hierarchy over the sorted outer values: the two ends
//! first, then the middle line with the ends as parents, then the middles of each half, and so
//! on. A line starts when its parents have ended; the parents' brackets give the guesses (the
//! smallest S and the largest P of the two; a boundary that is monotone between the parents lies
//! inside them), which the first two probes test. Lines of the same level run in parallel.
//! Without seeding every line starts at once from the full bracket.
//!
//! From the full bracket a log-scale line takes exactly
//! `2 + ceil(log2(ln(hi/lo) / ln(1 + rel_tol)))` runs ([`bisection_runs`]).
//!
//! `unstable` or `undecided` ends a line: its side of the boundary is unknown (an undecided
//! probe is never counted as stuck).

use std::collections::{HashMap, HashSet};

use serde::Serialize;

use crate::spec::{Boundary, PassSide, PointSpec, Scale, Sweep};
use crate::store::{Outcome, PointRecord, Store};
use crate::SweepError;

/// Runs a log-scale bisection from the full bracket takes (both ends plus the halvings);
/// for a linear scale an estimate with the tolerance relative to the bracket's smaller end.
pub fn bisection_runs(b: &Boundary) -> usize {
    let halvings = match b.scale {
        Scale::Log => ((b.hi / b.lo).ln() / (1.0 + b.rel_tol).ln()).log2().ceil(),
        Scale::Linear => {
            let m = b.lo.abs().min(b.hi.abs()).max(1e-300);
            ((b.hi - b.lo) / (b.rel_tol * m)).log2().ceil()
        }
    };
    2 + halvings.max(0.0) as usize
}

/// How a line ended (or where it stands).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LineStatus {
    /// Waiting for its parents.
    Waiting,
    /// Probing.
    Open,
    /// Bracketed to the tolerance.
    Done,
    /// Every probe passed: the critical value lies beyond the stuck end of the bracket.
    AllPass,
    /// Every probe was stuck: beyond the pass end.
    AllStuck,
    /// A probe ended unstable or undecided.
    Stopped,
}

/// A line's state, from its finished points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Line {
    pub outer: f64,
    pub status: LineStatus,
    /// Largest stuck value below `pass` (bisected-axis units).
    pub stuck: Option<f64>,
    /// Smallest passing value above `stuck`.
    pub pass: Option<f64>,
    /// Midpoint of the bracket (geometric on a log axis), when done.
    pub critical: Option<f64>,
    /// Finished points on the line.
    pub runs: usize,
    /// A stuck point lies on the pass side of a passing one.
    pub non_monotone: bool,
    /// The value of a stopping point.
    pub stopped_at: Option<f64>,
    /// Next value to run (open lines).
    #[serde(skip)]
    pub next: Option<f64>,
}

enum Side {
    Pass,
    Stuck,
    Stop,
}

fn side(o: Outcome) -> Side {
    match o {
        Outcome::Pass => Side::Pass,
        Outcome::Stuck => Side::Stuck,
        _ => Side::Stop,
    }
}

/// Coordinate in which larger means "more likely to pass".
fn t_of(b: &Boundary, v: f64) -> f64 {
    let u = match b.scale {
        Scale::Log => v.ln(),
        Scale::Linear => v,
    };
    match b.pass {
        PassSide::Above => u,
        PassSide::Below => -u,
    }
}

fn midpoint(b: &Boundary, integer: bool, s: f64, p: f64) -> Option<f64> {
    let m = match b.scale {
        Scale::Log => (s * p).sqrt(),
        Scale::Linear => 0.5 * (s + p),
    };
    let m = if integer { m.round() } else { m };
    let (a, c) = (s.min(p), s.max(p));
    (m > a && m < c).then_some(m)
}

fn converged(b: &Boundary, integer: bool, s: f64, p: f64) -> bool {
    let w = (p - s).abs();
    w <= b.rel_tol * s.abs().min(p.abs()) || (integer && w <= 1.0)
}

/// Guesses from the parents' final states: (stuck-side, pass-side).
fn seeds(b: &Boundary, parents: &[&Line]) -> (Option<f64>, Option<f64>) {
    if parents.is_empty()
        || parents.iter().any(|l| {
            matches!(
                l.status,
                LineStatus::Stopped | LineStatus::Waiting | LineStatus::Open
            )
        })
    {
        return (None, None);
    }
    let done: Vec<&&Line> = parents
        .iter()
        .filter(|l| l.status == LineStatus::Done)
        .collect();
    if done.is_empty() {
        return (None, None);
    }
    let any = |s: LineStatus| parents.iter().any(|l| l.status == s);
    // In t-space (larger passes) the stuck guess is the smallest S, the pass guess the largest P.
    let s = (!any(LineStatus::AllPass))
        .then(|| done.iter().filter_map(|l| l.stuck).collect::<Vec<_>>());
    let p = (!any(LineStatus::AllStuck))
        .then(|| done.iter().filter_map(|l| l.pass).collect::<Vec<_>>());
    (
        s.and_then(|v| {
            v.into_iter()
                .reduce(|a, c| if t_of(b, c) < t_of(b, a) { c } else { a })
        }),
        p.and_then(|v| {
            v.into_iter()
                .reduce(|a, c| if t_of(b, c) > t_of(b, a) { c } else { a })
        }),
    )
}

/// The line's state given its finished points `(value, outcome)` and guesses.
fn line_state(
    b: &Boundary,
    integer: bool,
    outer: f64,
    pts: &[(f64, Outcome)],
    guess: (Option<f64>, Option<f64>),
) -> Line {
    let t = |v: f64| t_of(b, v);
    let mut line = Line {
        outer,
        status: LineStatus::Open,
        stuck: None,
        pass: None,
        critical: None,
        runs: pts.len(),
        non_monotone: false,
        stopped_at: None,
        next: None,
    };
    let mut stuck: Option<f64> = None;
    for &(v, o) in pts {
        match side(o) {
            Side::Stop => {
                line.status = LineStatus::Stopped;
                line.stopped_at = Some(v);
            }
            Side::Stuck => {
                if stuck.is_none_or(|s| t(v) > t(s)) {
                    stuck = Some(v);
                }
            }
            Side::Pass => {}
        }
    }
    // P: the smallest passing value above S; stuck points above it flag non-monotonicity.
    let pass = pts
        .iter()
        .filter(|&&(v, o)| matches!(side(o), Side::Pass) && stuck.is_none_or(|s| t(v) > t(s)))
        .map(|&(v, _)| v)
        .reduce(|a, c| if t(c) < t(a) { c } else { a });
    let below_stuck_pass = pts
        .iter()
        .any(|&(v, o)| matches!(side(o), Side::Pass) && stuck.is_some_and(|s| t(v) < t(s)));
    line.non_monotone = below_stuck_pass;
    line.stuck = stuck;
    line.pass = pass;
    if line.status == LineStatus::Stopped {
        return line;
    }
    let (stuck_end, pass_end) = if t(b.lo) < t(b.hi) {
        (b.lo, b.hi)
    } else {
        (b.hi, b.lo)
    };
    let probed = |v: f64| pts.iter().any(|&(w, _)| w == v);
    match (stuck, pass) {
        (_, None) => {
            let g = guess.1.filter(|&g| {
                !probed(g) && stuck.is_none_or(|s| t(g) > t(s)) && t(g) <= t(pass_end)
            });
            if let Some(g) = g {
                line.next = Some(g);
            } else if !probed(pass_end) {
                line.next = Some(pass_end);
            } else {
                line.status = LineStatus::AllStuck;
            }
        }
        (None, Some(p)) => {
            let g = guess
                .0
                .filter(|&g| !probed(g) && t(g) < t(p) && t(g) >= t(stuck_end));
            if let Some(g) = g {
                line.next = Some(g);
            } else if !probed(stuck_end) {
                line.next = Some(stuck_end);
            } else {
                line.status = LineStatus::AllPass;
            }
        }
        (Some(s), Some(p)) => {
            let m = if converged(b, integer, s, p) {
                None
            } else {
                midpoint(b, integer, s, p)
            };
            match m {
                Some(m) => line.next = Some(m),
                None => {
                    line.status = LineStatus::Done;
                    line.critical = Some(match b.scale {
                        Scale::Log => (s * p).sqrt(),
                        Scale::Linear => 0.5 * (s + p),
                    });
                }
            }
        }
    }
    line
}

/// Parents of each line in the seeding hierarchy over sorted indices.
fn hierarchy(n: usize) -> Vec<Vec<usize>> {
    let mut parents = vec![vec![]; n];
    fn split(a: usize, b: usize, parents: &mut Vec<Vec<usize>>) {
        if b <= a + 1 {
            return;
        }
        let m = (a + b) / 2;
        parents[m] = vec![a, b];
        split(a, m, parents);
        split(m, b, parents);
    }
    if n >= 2 {
        split(0, n - 1, &mut parents);
    }
    parents
}

/// Verifies that records belong to this sweep (same config as the sweep gives for their
/// parameters), caching the answer per hash.
pub struct Membership {
    ok: HashMap<String, bool>,
}

impl Default for Membership {
    fn default() -> Self {
        Self::new()
    }
}

impl Membership {
    pub fn new() -> Self {
        Membership { ok: HashMap::new() }
    }
    /// The record's values in axis order, if it is a point of `sweep`.
    pub fn values(&mut self, sweep: &Sweep, r: &PointRecord) -> Option<Vec<f64>> {
        let v = sweep.values_of(&r.params)?;
        let ok = *self
            .ok
            .entry(r.hash.clone())
            .or_insert_with(|| sweep.point(&v).map(|p| p.hash == r.hash).unwrap_or(false));
        ok.then_some(v)
    }
}

/// The states of all lines of a boundary sweep, in the order of the outer axis values.
pub fn lines(sweep: &Sweep, points: &[PointRecord], member: &mut Membership) -> Vec<Line> {
    let b = sweep.boundary.as_ref().expect("boundary mode");
    let integer = sweep.axes[b.bisect].integer;
    let outer_vals = &sweep.axes[b.outer].values;
    let mut own: Vec<Vec<(f64, Outcome)>> = vec![vec![]; outer_vals.len()];
    let index: HashMap<u64, usize> = outer_vals
        .iter()
        .enumerate()
        .map(|(i, v)| (v.to_bits(), i))
        .collect();
    for r in points {
        let Some(v) = member.values(sweep, r) else {
            continue;
        };
        if let Some(&i) = index.get(&v[b.outer].to_bits()) {
            own[i].push((v[b.bisect], r.outcome));
        }
    }
    let mut order: Vec<usize> = (0..outer_vals.len()).collect();
    order.sort_by(|&i, &j| outer_vals[i].total_cmp(&outer_vals[j]));
    let parents = if b.seed {
        hierarchy(order.len())
    } else {
        vec![vec![]; order.len()]
    };
    // Levels: a line's state needs its parents' final states.
    let mut states: Vec<Option<Line>> = vec![None; outer_vals.len()];
    let mut remaining: Vec<usize> = (0..order.len()).collect();
    while !remaining.is_empty() {
        let mut next = vec![];
        for &k in &remaining {
            let ps: Vec<usize> = parents[k].iter().map(|&p| order[p]).collect();
            if ps.iter().any(|&p| states[p].is_none()) {
                next.push(k);
                continue;
            }
            let par: Vec<&Line> = ps
                .iter()
                .map(|&p| states[p].as_ref().expect("set"))
                .collect();
            let i = order[k];
            let pending = par
                .iter()
                .any(|l| matches!(l.status, LineStatus::Open | LineStatus::Waiting));
            let line = if pending {
                Line {
                    outer: outer_vals[i],
                    status: LineStatus::Waiting,
                    stuck: None,
                    pass: None,
                    critical: None,
                    runs: own[i].len(),
                    non_monotone: false,
                    stopped_at: None,
                    next: None,
                }
            } else {
                line_state(b, integer, outer_vals[i], &own[i], seeds(b, &par))
            };
            states[i] = Some(line);
        }
        assert!(next.len() < remaining.len(), "the hierarchy has no cycles");
        remaining = next;
    }
    states.into_iter().map(|s| s.expect("every line")).collect()
}

/// The planner of a sweep.
pub struct Planner {
    kind: Kind,
}

enum Kind {
    Grid {
        points: Vec<PointSpec>,
        cursor: usize,
    },
    Boundary {
        member: Membership,
    },
}

impl Planner {
    pub fn new(sweep: &Sweep) -> Result<Self, SweepError> {
        let kind = match &sweep.boundary {
            None => {
                let mut seen = HashSet::new();
                let mut points = vec![];
                for v in sweep.grid() {
                    let p = sweep.point(&v)?;
                    if seen.insert(p.hash.clone()) {
                        points.push(p);
                    }
                }
                Kind::Grid { points, cursor: 0 }
            }
            Some(_) => Kind::Boundary {
                member: Membership::new(),
            },
        };
        Ok(Planner { kind })
    }

    /// Up to `limit` points to start now: not finished, not in flight.
    pub fn ready(
        &mut self,
        sweep: &Sweep,
        store: &Store,
        in_flight: &HashSet<String>,
        limit: usize,
    ) -> Result<Vec<PointSpec>, SweepError> {
        let mut out = vec![];
        match &mut self.kind {
            Kind::Grid { points, cursor } => {
                while *cursor < points.len() && out.len() < limit {
                    let p = &points[*cursor];
                    if store.get(&p.hash).is_none() && !in_flight.contains(&p.hash) {
                        out.push(p.clone());
                    }
                    *cursor += 1;
                }
            }
            Kind::Boundary { member } => {
                let b = sweep.boundary.as_ref().expect("boundary mode");
                for line in lines(sweep, &store.points, member) {
                    if out.len() >= limit {
                        break;
                    }
                    let Some(v) = line.next else { continue };
                    let mut vals = vec![0.0; 2];
                    vals[b.outer] = line.outer;
                    vals[b.bisect] = v;
                    let p = sweep.point(&vals)?;
                    if !in_flight.contains(&p.hash) && store.get(&p.hash).is_none() {
                        out.push(p);
                    }
                }
            }
        }
        Ok(out)
    }

    /// Points still to run: exact for a grid, an estimate for boundary mode.
    pub fn remaining(&mut self, sweep: &Sweep, store: &Store) -> usize {
        match &mut self.kind {
            Kind::Grid { points, .. } => points
                .iter()
                .filter(|p| store.get(&p.hash).is_none())
                .count(),
            Kind::Boundary { member } => {
                let b = sweep.boundary.as_ref().expect("boundary mode");
                let full = bisection_runs(b);
                lines(sweep, &store.points, member)
                    .iter()
                    .map(|l| match l.status {
                        LineStatus::Open | LineStatus::Waiting => {
                            full.saturating_sub(l.runs).max(1)
                        }
                        _ => 0,
                    })
                    .sum()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hierarchy_parents() {
        let h = hierarchy(5);
        assert!(h[0].is_empty() && h[4].is_empty());
        assert_eq!(h[2], vec![0, 4]);
        assert_eq!(h[1], vec![0, 2]);
        assert_eq!(h[3], vec![2, 4]);
        assert!(hierarchy(1)[0].is_empty());
    }
}
