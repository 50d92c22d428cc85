//! `squeeze bench lattice`: kernel speed against the memory bandwidth measured in the same run.
//! `squeeze bench coupled`: the cost of a coupled step against the bare fluid step.

use clap::{Args, Subcommand, ValueEnum};
use serde::Serialize;
use squeeze_lattice::bench::{bench_lattice, time_lattice, KernelSample, Triad};
use squeeze_lattice::{isa_name, Duct, Geometry, GeometryConfig, Layout, Pattern, Precision};

#[derive(Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchWhat,
}

#[derive(Subcommand)]
pub enum BenchWhat {
    /// Fluid-node updates per second of the lattice kernel.
    Lattice(LatticeBench),
    /// A full coupled step (capsule + fluid) against the bare fluid step on the paper domain
    /// (208 x 52 x 52, neck d = 5.5, L = 100): the coupling's cost.
    Coupled(CoupledBench),
}

#[derive(Args)]
pub struct CoupledBench {
    /// Capsule radius R0 in lattice units (the paper's runs: 5.5 to 8).
    #[arg(long, default_value_t = 8.0)]
    pub radius: f64,
    /// Mesh faces, 20 n^2 (80, 320, 720, 1280, 2000, ...).
    #[arg(long, default_value_t = 1280)]
    pub faces: usize,
    /// Steps per round of each kind (rounded up to whole AA cycles).
    #[arg(long, default_value_t = 20)]
    pub steps: u64,
    /// Rounds; the kinds of step alternate one AA cycle at a time and medians are reported.
    #[arg(long, default_value_t = 10)]
    pub repeats: usize,
    /// Independent trials, each with freshly allocated lattices (where their memory lands
    /// moves a lattice's speed by several per cent): one line per trial, then the medians
    /// and how many trials had an overhead of at most 10 % (with --json: `trials`, the list
    /// of reports, and `median_overhead`, `median_own_overhead`, and the counts at most 10 %,
    /// `within_target` and `own_within_target`).
    #[arg(long, default_value_t = 1)]
    pub trials: usize,
    /// Threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Clone, Copy, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BenchGeometry {
    /// Fully periodic box: every node fluid.
    Periodic,
    /// Square duct filling the cross-section.
    Duct,
    /// The paper's constriction: duct with a neck of radius 5.5 and length 100 (scaled to nx).
    Constriction,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Prec {
    F64,
    F32,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Pat {
    Aa,
    Ab,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Lay {
    Auto,
    Dense,
    Compact,
}

#[derive(Args)]
pub struct LatticeBench {
    /// Domain size NXxNYxNZ.
    #[arg(long, default_value = "208x52x52")]
    pub size: String,
    /// Steps per sample.
    #[arg(long, default_value_t = 100)]
    pub steps: u64,
    #[arg(long, value_enum, default_value = "f64")]
    pub precision: Prec,
    /// Threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    #[arg(long, value_enum, default_value = "periodic")]
    pub geometry: BenchGeometry,
    /// Streaming pattern.
    #[arg(long, value_enum, default_value = "aa")]
    pub pattern: Pat,
    /// Population layout (auto: compact where the geometry leaves many nodes solid).
    #[arg(long, value_enum, default_value = "auto")]
    pub layout: Lay,
    /// Samples, alternating kernel and triad; the median is reported.
    #[arg(long, default_value_t = 5)]
    pub samples: usize,
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Report {
    size: [usize; 3],
    geometry: BenchGeometry,
    precision: &'static str,
    pattern: &'static str,
    /// The population layout that ran.
    layout: &'static str,
    /// Nodes stored per node of the box.
    stored_fraction: f64,
    isa: &'static str,
    threads: usize,
    fluid_nodes: usize,
    /// Fluid nodes on the scalar path (next to a wall, or at the periodic x ends).
    edge_nodes: usize,
    fluid_fraction: f64,
    steps: u64,
    mlups: f64,
    mlups_all: Vec<f64>,
    bytes_per_update: usize,
    kernel_gbs: f64,
    triad_gbs: f64,
    triad_all: Vec<f64>,
    kernel_over_triad: f64,
}

fn parse_size(s: &str) -> anyhow::Result<[usize; 3]> {
    let v: Vec<usize> = s
        .split(['x', ','])
        .map(|p| p.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("--size: expected NXxNYxNZ (e.g. 208x52x52), got {s:?}"))?;
    if v.len() != 3 || v.iter().any(|&n| !(3..=4096).contains(&n)) {
        anyhow::bail!("--size: expected three extents in [3, 4096] as NXxNYxNZ, got {s:?}");
    }
    Ok([v[0], v[1], v[2]])
}

fn geometry(size: [usize; 3], g: BenchGeometry) -> anyhow::Result<Geometry> {
    let [nx, ny, nz] = size;
    let cfg = match g {
        BenchGeometry::Periodic => GeometryConfig::plain(nx, ny, nz, Duct::Periodic),
        BenchGeometry::Duct => GeometryConfig::plain(nx, ny, nz, Duct::Square),
        BenchGeometry::Constriction => {
            let l = ((100.0 * nx as f64 / 208.0).round() as usize).max(1);
            GeometryConfig::constriction(nx, ny, nz, 5.5 * ny.min(nz) as f64 / 52.0, l)
        }
    };
    Ok(cfg.resolve()?)
}

pub fn run(a: BenchArgs) -> anyhow::Result<()> {
    let b = match a.what {
        BenchWhat::Lattice(b) => b,
        BenchWhat::Coupled(c) => return coupled(c),
    };
    if b.samples == 0 || b.steps == 0 {
        anyhow::bail!("--samples and --steps must be at least 1");
    }
    let size = parse_size(&b.size)?;
    let geom = geometry(size, b.geometry)?;
    let threads = b.threads.unwrap_or(0);
    crate::with_threads(threads, || {
        let pattern = match b.pattern {
            Pat::Aa => Pattern::Aa,
            Pat::Ab => Pattern::Ab,
        };
        let precision = match b.precision {
            Prec::F64 => Precision::F64,
            Prec::F32 => Precision::F32,
        };
        let mut triad = Triad::new(1 << 25);
        let mut ks: Vec<KernelSample> = Vec::new();
        let mut ts = Vec::new();
        let layout = match b.layout {
            Lay::Auto => Layout::Auto,
            Lay::Dense => Layout::Dense,
            Lay::Compact => Layout::Compact,
        };
        let (fluid_nodes, len, edge_nodes, compact, stored);
        macro_rules! sample {
            ($t:ty) => {{
                let mut lat = bench_lattice::<$t>(&geom, pattern, layout);
                lat.run(10);
                fluid_nodes = lat.n_fluid();
                edge_nodes = lat.n_edge();
                len = lat.len();
                compact = lat.node_map().is_compact();
                stored = lat.node_map().len();
                for _ in 0..b.samples {
                    ks.push(time_lattice(&mut lat, b.steps));
                    ts.push(triad.run());
                }
            }};
        }
        match precision {
            Precision::F64 => sample!(f64),
            Precision::F32 => sample!(f32),
        }
        let median = |mut v: Vec<f64>| {
            v.sort_by(|a, b| a.partial_cmp(b).unwrap());
            v[v.len() / 2]
        };
        let mlups_all: Vec<f64> = ks.iter().map(|k| k.mlups).collect();
        let mlups = median(mlups_all.clone());
        let bytes = ks[0].bytes_per_update;
        let kernel_gbs = mlups * 1e6 * bytes as f64 / 1e9;
        let triad_gbs = median(ts.clone());
        let r = Report {
            size,
            geometry: b.geometry,
            precision: match precision {
                Precision::F64 => "f64",
                Precision::F32 => "f32",
            },
            pattern: match pattern {
                Pattern::Aa => "aa",
                Pattern::Ab => "ab",
            },
            layout: if compact { "compact" } else { "dense" },
            stored_fraction: stored as f64 / len as f64,
            isa: isa_name(),
            threads: rayon::current_num_threads(),
            fluid_nodes,
            edge_nodes,
            fluid_fraction: fluid_nodes as f64 / len as f64,
            steps: b.steps,
            mlups,
            mlups_all,
            bytes_per_update: bytes,
            kernel_gbs,
            triad_gbs,
            triad_all: ts,
            kernel_over_triad: kernel_gbs / triad_gbs,
        };
        if b.json {
            outln!("{}", serde_json::to_string(&r)?);
        } else {
            outln!(
                "{}x{}x{} {} {} {} {} layout ({} threads, {}): {:.1} MLUPS (median of {}), {} B/update -> {:.1} GB/s; triad {:.1} GB/s; ratio {:.2}; fluid fraction {:.3}, edge fraction {:.3}",
                size[0], size[1], size[2], r.pattern, r.precision, match b.geometry { BenchGeometry::Periodic => "periodic", BenchGeometry::Duct => "duct", BenchGeometry::Constriction => "constriction" },
                r.layout, r.threads, r.isa, mlups, b.samples, bytes, kernel_gbs, triad_gbs, r.kernel_over_triad, r.fluid_fraction, edge_nodes as f64 / fluid_nodes as f64
            );
        }
        Ok(())
    })
}

/// `squeeze bench coupled`: [`squeeze_sim::bench::coupled_overhead`] on the paper case.
fn coupled(c: CoupledBench) -> anyhow::Result<()> {
    if c.steps == 0 || c.steps > 100_000 {
        anyhow::bail!("--steps must be in [1, 100000], got {}", c.steps);
    }
    if c.repeats == 0 || c.repeats > 10_000 {
        anyhow::bail!("--repeats must be in [1, 10000], got {}", c.repeats);
    }
    if c.trials == 0 || c.trials > 100 {
        anyhow::bail!("--trials must be in [1, 100], got {}", c.trials);
    }
    let (geom, fluid, mut container) = squeeze_sim::bench::paper_case(c.radius);
    container.faces = c.faces;
    crate::with_threads(c.threads.unwrap_or(0), || {
        if c.trials > 1 {
            return trials(&c, &geom, &fluid, &container);
        }
        let o =
            squeeze_sim::bench::coupled_overhead(&geom, &fluid, &container, c.steps, c.repeats)?;
        if c.json {
            outln!("{}", serde_json::to_string(&o)?);
            return Ok(());
        }
        let ms = |s: f64| s * 1e3;
        let p = &o.phases;
        outln!(
            "paper domain, R0 = {}, {} vertices, {} threads, {} steps of each kind (medians):",
            c.radius,
            o.vertices,
            rayon::current_num_threads(),
            o.steps
        );
        outln!(
            "  coupled step {:.3} ms; bare fluid step {:.3} ms ({:+.1} %); the coupled run's own lattice unforced {:.3} ms ({:+.1} %)",
            ms(o.coupled_step),
            ms(o.fluid_step),
            100.0 * o.overhead,
            ms(o.own_fluid_step),
            100.0 * o.own_overhead
        );
        outln!(
            "  coupling outside the sweep {:.3} ms ({:.1} % of the fluid step): forces and fit {:.3}, spread {:.3}, velocity read {:.3}, node update {:.3} ms; fluid step inside {:.3} ms",
            ms(o.coupling),
            100.0 * o.coupling_share,
            ms(p.forces_and_fit),
            ms(p.spread),
            ms(p.sample),
            ms(p.advect),
            ms(o.coupled_fluid_step)
        );
        outln!("  {}", cache_state(&o));
        let verdict = |x: f64| if x <= 0.10 { "yes" } else { "no" };
        outln!(
            "  overhead at most 10 %: {} against the bare lattice, {} against the own lattice",
            verdict(o.overhead),
            verdict(o.own_overhead)
        );
        Ok(())
    })
}

/// `squeeze bench coupled --trials N`: the benchmark N times over, each with its own lattices.
fn trials(
    c: &CoupledBench,
    geom: &squeeze_lattice::GeometryConfig,
    fluid: &squeeze_lattice::FluidConfig,
    container: &squeeze_sim::ContainerConfig,
) -> anyhow::Result<()> {
    let mut all: Vec<squeeze_sim::bench::Overhead> = Vec::with_capacity(c.trials);
    for t in 0..c.trials {
        let o = squeeze_sim::bench::coupled_overhead(geom, fluid, container, c.steps, c.repeats)?;
        if !c.json {
            outln!(
                "trial {}: coupled {:.3} ms, bare {:.3} ms ({:+.1} %), own lattice {:.3} ms ({:+.1} %), coupling {:.3} ms",
                t + 1,
                o.coupled_step * 1e3,
                o.fluid_step * 1e3,
                100.0 * o.overhead,
                o.own_fluid_step * 1e3,
                100.0 * o.own_overhead,
                o.coupling * 1e3
            );
            outln!("  {}", cache_state(&o));
        }
        all.push(o);
    }
    let median = |f: &dyn Fn(&squeeze_sim::bench::Overhead) -> f64| median_of(all.iter().map(f));
    let (bare, own) = (median(&|o| o.overhead), median(&|o| o.own_overhead));
    let within = |f: &dyn Fn(&squeeze_sim::bench::Overhead) -> f64| {
        all.iter().filter(|o| f(o) <= 0.10).count()
    };
    let (wb, wo) = (within(&|o| o.overhead), within(&|o| o.own_overhead));
    // The same against the bare lattice, split by where the two threads sat.
    let by_state = [Some(true), Some(false), None].map(|state| {
        let v: Vec<f64> = all
            .iter()
            .filter(|o| o.shared_cache() == state)
            .map(|o| o.overhead)
            .collect();
        let within = v.iter().filter(|&&x| x <= 0.10).count();
        (v.len(), within, median_of(v.into_iter()))
    });
    if c.json {
        let state = |(n, w, m): (usize, usize, f64)| serde_json::json!({"trials": n, "within_target": w, "median_overhead": if n > 0 { Some(m) } else { None }});
        let v = serde_json::json!({
            "trials": all,
            "median_overhead": bare,
            "median_own_overhead": own,
            "within_target": wb,
            "own_within_target": wo,
            "shared_cache": state(by_state[0]),
            "across_dies": state(by_state[1]),
            "unclassified": state(by_state[2]),
        });
        outln!("{v}");
        return Ok(());
    }
    outln!(
        "median over {} trials: {:+.1} % against the bare lattice ({wb} of them within +10 %), {:+.1} % against the own lattice ({wo} within)",
        c.trials,
        100.0 * bare,
        100.0 * own
    );
    for ((n, w, m), what) in by_state.into_iter().zip([
        "threads sharing a last-level cache",
        "threads on different dies",
        "cache sharing unknown or changed during the trial",
    ]) {
        if n > 0 {
            outln!(
                "  {what}: {n} trials, median {:+.1} % against the bare lattice ({w} within +10 %)",
                100.0 * m
            );
        }
    }
    Ok(())
}

/// Median of a sequence (the mean of the middle two for an even count; NaN if empty).
fn median_of(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// One line on where the benchmark's two threads sat: the coupling's phases pass data between
/// the threads, which costs several times more when their cores do not share a cache.
fn cache_state(o: &squeeze_sim::bench::Overhead) -> String {
    let ns = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.0}"));
    let [a, b] = o.round_trip_ns;
    let what = match o.shared_cache() {
        Some(true) => "the threads' cores share a last-level cache",
        Some(false) => {
            "the threads' cores sit on different dies (every line they pass crosses them)"
        }
        None => "cache sharing unknown or changed during the run",
    };
    format!(
        "core-to-core round trip {} ns before, {} ns after: {what}",
        ns(a),
        ns(b)
    )
}
