//! Cost of the coupling: a coupled step against a bare fluid step on the same lattice.

use std::time::Instant;

use serde::Serialize;
use squeeze_lattice::{
    FluidConfig, ForcedSpan, Geometry, GeometryConfig, Lattice, Precision, Real,
};

use crate::config::ContainerConfig;
use crate::coupled::{Coupled, PhaseTimes};
use crate::SimError;

/// The benchmark case of the coupling: the paper's domain (208 × 52 × 52, neck d = 5.5, L = 100),
/// body force 1e-4 along x, and a default capsule of radius `r0`.
pub fn paper_case(r0: f64) -> (GeometryConfig, FluidConfig, ContainerConfig) {
    (
        GeometryConfig::constriction(208, 52, 52, 5.5, 100),
        FluidConfig {
            body_force: [1e-4, 0.0, 0.0],
            ..FluidConfig::default()
        },
        ContainerConfig::with_radius(r0),
    )
}

/// Timings of [`coupled_overhead`].
#[derive(Clone, Debug, Serialize)]
pub struct Overhead {
    /// Seconds per bare fluid step (no force field), median over the interleaved cycles.
    pub fluid_step: f64,
    /// Seconds per bare fluid step with the per-node force field enabled (zero).
    pub fluid_field_step: f64,
    /// Seconds per full coupled step.
    pub coupled_step: f64,
    /// coupled / bare - 1.
    pub overhead: f64,
    /// Seconds per fluid step of the coupled run's own lattice with its forces switched off
    /// (the same memory as the coupled step: two lattices of the same size differ by a few
    /// per cent in speed, depending on where their pages landed).
    pub own_fluid_step: f64,
    /// coupled / own bare - 1: the coupling's cost, free of that placement effect.
    pub own_overhead: f64,
    /// Median seconds of the fluid step inside the coupled steps (the phase means below are
    /// means, which a noisy machine pulls up).
    pub coupled_fluid_step: f64,
    /// Mean seconds per coupled step in each phase (see [`PhaseTimes`]).
    pub phases: PhaseTimes,
    /// Mean seconds per step of the coupling outside the fluid sweep (the phases but the fluid).
    pub coupling: f64,
    /// `coupling / own_fluid_step`: the share of the coupling outside the sweep, the part of
    /// the overhead that does not depend on how the two fluid steps compared happen to run.
    pub coupling_share: f64,
    pub fluid_nodes: usize,
    pub vertices: usize,
    pub steps: u64,
    /// Nanoseconds for a cache line to go from one of the first two cores to the other and
    /// back ([`thread_round_trip`]), before and after the timed cycles; `None` where it could
    /// not be measured (one core, or a core that did not answer).
    pub round_trip_ns: [Option<f64>; 2],
}

impl Overhead {
    /// Whether the two threads shared a last-level cache during the benchmark, as far as the
    /// round trips before and after tell (`None` if either is missing or they disagree).
    pub fn shared_cache(&self) -> Option<bool> {
        match self.round_trip_ns {
            [Some(a), Some(b)] if (a < SHARED_CACHE_NS) == (b < SHARED_CACHE_NS) => {
                Some(a < SHARED_CACHE_NS)
            }
            _ => None,
        }
    }
}

/// Round trips below this (ns) mean that the two cores share a last-level cache. Measured on
/// this project's 2-vCPU machines: 72-87 ns when they do, 446-475 ns when the hypervisor has put
/// them on different dies (the two states alternate every few minutes).
pub const SHARED_CACHE_NS: f64 = 200.0;

/// The time for a cache line to travel from one core to another and back: two threads pinned to
/// the first two cores the process may use hand a counter back and forth (the median of seven
/// runs of 20 000 round trips, in nanoseconds). About 80 ns when the cores share a last-level
/// cache and several hundred when they sit on different dies: in that state every line that one
/// thread writes and the other reads crosses the dies, which makes the coupling's phases (each
/// split over both threads) up to 60 % slower while the fluid sweep, which streams from memory,
/// is not. `None` with fewer than two cores, off Linux, or if the other thread does not answer
/// within 50 ms.
pub fn thread_round_trip() -> Option<f64> {
    use std::sync::atomic::{AtomicU64, Ordering};
    let cpus = allowed_cpus();
    if cpus.len() < 2 {
        return None;
    }
    const TRIPS: u64 = 20_000;
    const RUNS: u64 = 7;
    let flag = AtomicU64::new(0);
    let give_up = std::time::Duration::from_millis(50);
    // Waits until `flag` holds `v`; false after `give_up`.
    let wait = |v: u64| {
        let start = Instant::now();
        let mut spins = 0u32;
        while flag.load(Ordering::Acquire) != v {
            spins = spins.wrapping_add(1);
            if spins.is_multiple_of(1024) && start.elapsed() > give_up {
                return false;
            }
            std::hint::spin_loop();
        }
        true
    };
    let failed = std::sync::atomic::AtomicBool::new(false);
    let mut times = Vec::new();
    std::thread::scope(|s| {
        s.spawn(|| {
            pin_to(cpus[1]);
            for i in 0..TRIPS * RUNS {
                if failed.load(Ordering::Relaxed) || !wait(2 * i + 1) {
                    failed.store(true, Ordering::Relaxed);
                    return;
                }
                flag.store(2 * i + 2, Ordering::Release);
            }
        });
        // The measuring thread is a fresh one too, so that the caller's affinity is untouched.
        s.spawn(|| {
            pin_to(cpus[0]);
            for run in 0..RUNS {
                let start = Instant::now();
                for i in run * TRIPS..(run + 1) * TRIPS {
                    flag.store(2 * i + 1, Ordering::Release);
                    if !wait(2 * i + 2) {
                        failed.store(true, Ordering::Relaxed);
                        return;
                    }
                }
                times.push(start.elapsed().as_secs_f64() * 1e9 / TRIPS as f64);
            }
        });
    });
    if failed.load(Ordering::Relaxed) || times.len() != RUNS as usize {
        return None;
    }
    times.sort_by(f64::total_cmp);
    Some(times[times.len() / 2])
}

/// The cores this process may run on (Linux; elsewhere none, which disables the probe).
fn allowed_cpus() -> Vec<usize> {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: a zeroed cpu_set_t is valid; the call writes at most its size.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
                return Vec::new();
            }
            (0..libc::CPU_SETSIZE as usize)
                .filter(|&c| libc::CPU_ISSET(c, &set))
                .collect()
        }
    }
    #[cfg(not(target_os = "linux"))]
    Vec::new()
}

/// Pins the calling thread to core `cpu` (Linux; a no-op elsewhere or on failure).
fn pin_to(cpu: usize) {
    #[cfg(target_os = "linux")]
    // SAFETY: as in `allowed_cpus`; affects the calling thread only.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = cpu;
}

/// Times bare fluid steps, bare steps with the (zero) force field enabled, coupled steps on
/// `geometry` with the capsule `container`, and the coupled run's own lattice stepped without
/// its forces, interleaved two timed steps (one AA cycle) at a time, each after two untimed
/// steps of the same kind and in an order rotated from cycle to cycle, so that all see the
/// same machine: `repeats` rounds of `steps`
/// cycles each, and the median cycle of each kind is reported (per step). Interleaving this
/// finely keeps the ratio stable on a machine whose speed drifts from second to second.
pub fn coupled_overhead(
    geometry: &GeometryConfig,
    fluid: &FluidConfig,
    container: &ContainerConfig,
    steps: u64,
    repeats: usize,
) -> Result<Overhead, SimError> {
    let geom = geometry.resolve()?;
    // The precision's one dispatch: the benchmark itself is generic over it.
    match fluid.precision {
        Precision::F64 => overhead_on::<f64>(&geom, fluid, container, steps, repeats),
        Precision::F32 => overhead_on::<f32>(&geom, fluid, container, steps, repeats),
    }
}

/// [`coupled_overhead`] in the precision `T` of the lattices.
fn overhead_on<T: Real>(
    geom: &Geometry,
    fluid: &FluidConfig,
    container: &ContainerConfig,
    steps: u64,
    repeats: usize,
) -> Result<Overhead, SimError> {
    let round_trip_before = thread_round_trip();
    let coll = fluid.validate()?;
    let lattice = || {
        Lattice::<T>::with_layout(
            geom,
            fluid.tau,
            coll,
            fluid.body_force,
            fluid.pattern,
            fluid.layout,
        )
    };
    let mut bare = lattice();
    let mut field = lattice();
    field.enable_force_field();
    let mut sim = Coupled::<T>::new(geom, fluid, container)?;
    bare.run(2);
    field.run(2);
    for _ in 0..2 {
        sim.step_unobserved()?;
    }
    let cycles = (steps.max(2) / 2) as usize * repeats.max(1);
    sim.reset_times();
    let mut t = [Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    let mut saved = Vec::new();
    // All three on a pool thread (as `Coupled::step` runs itself), so that neither side pays
    // for handing its parallel sweeps to the pool from outside.
    rayon::scope(|_| -> Result<(), SimError> {
        for cycle in 0..cycles {
            // The four kinds in turn, the order rotated by one kind per cycle, so that none is
            // always timed at the same point of the cycle (after the same other kind).
            for kind in (0..4).map(|k| (k + cycle) % 4) {
                match kind {
                    // Each kind of step is timed after two untimed steps of its own: the first
                    // steps on a lattice after another lattice's are slower (its lines and pages
                    // are no longer cached), which a real run never sees.
                    0 => {
                        bare.run(2);
                        let s = Instant::now();
                        bare.run(2);
                        t[0].push(s.elapsed().as_secs_f64() / 2.0);
                    }
                    1 => {
                        field.run(2);
                        let s = Instant::now();
                        field.run(2);
                        t[1].push(s.elapsed().as_secs_f64() / 2.0);
                    }
                    2 => {
                        sim.step_unobserved()?;
                        sim.step_unobserved()?;
                        let fluid_before = sim.times.fluid;
                        let s = Instant::now();
                        sim.step_unobserved()?;
                        sim.step_unobserved()?;
                        t[2].push(s.elapsed().as_secs_f64() / 2.0);
                        t[4].push((sim.times.fluid - fluid_before) / 2.0);
                    }
                    _ => {
                        // The coupled run's lattice alone: its forced spans set aside (the
                        // kernel then ignores the field), steps, spans restored. The fluid runs
                        // four steps ahead of the membrane, which changes nothing for the
                        // timing.
                        let spans = forced_spans(&mut sim.fluid);
                        saved.clear();
                        saved.extend_from_slice(spans);
                        spans.fill(ForcedSpan::NONE);
                        sim.fluid.run(2);
                        let s = Instant::now();
                        sim.fluid.run(2);
                        t[3].push(s.elapsed().as_secs_f64() / 2.0);
                        forced_spans(&mut sim.fluid).copy_from_slice(&saved);
                    }
                }
            }
        }
        Ok(())
    })?;
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let [mut a, mut b, mut c, mut d, mut e] = t;
    let best = [
        median(&mut a),
        median(&mut b),
        median(&mut c),
        median(&mut d),
        median(&mut e),
    ];
    Ok(Overhead {
        fluid_step: best[0],
        fluid_field_step: best[1],
        coupled_step: best[2],
        overhead: best[2] / best[0] - 1.0,
        own_fluid_step: best[3],
        own_overhead: best[2] / best[3] - 1.0,
        coupled_fluid_step: best[4],
        phases: sim.times.per_step(),
        coupling: sim.times.coupling_per_step(),
        coupling_share: sim.times.coupling_per_step() / best[3],
        fluid_nodes: bare.n_fluid(),
        vertices: sim.capsule.x.len(),
        steps: cycles as u64 * 2,
        round_trip_ns: [round_trip_before, thread_round_trip()],
    })
}

/// The lattice's per-row forced spans.
fn forced_spans<T: Real>(fluid: &mut Lattice<T>) -> &mut [ForcedSpan] {
    fluid.force_field_rows_mut().1
}
