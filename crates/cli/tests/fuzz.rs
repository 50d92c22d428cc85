//! Seeded fuzzing of everything a user feeds squeeze: run configs, sweep files, meshes and the
//! theory commands' arguments. Every case must end without a panic, an abort or a signal (the
//! child runs under an address-space limit a few GiB above its memory budget, so an allocation
//! the budget did not allow aborts and fails the test), and every refusal must exit 2 naming
//! the key, the file or the flag.

mod common;

use common::{run_in, tmp, SWEEP_BASE};

/// xorshift64*: a fixed seed gives the same cases on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545F4914F6CDD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

/// Values a config or sweep key may be set to: extremes, wrong types, wrong lengths.
fn toml_values() -> Vec<String> {
    let mut v: Vec<String> = [
        "0",
        "-1",
        "1",
        "2",
        "3",
        "7",
        "1024",
        "4096",
        "4097",
        "2147483648",
        "4294967296",
        "9223372036854775807",
        "-9223372036854775808",
        "18446744073709551615",
        "0.5",
        "2.5",
        "1e15",
        "1e300",
        "-1e300",
        "1e-300",
        "nan",
        "inf",
        "-inf",
        "true",
        "\"x\"",
        "\"finite\"",
        "\"interpolated\"",
        "\"staircase\"",
        "[]",
        "[1, 2]",
        "[1, 2, 3, 4]",
        "[1e300, 0, 0]",
        "[nan, 0, 0]",
        "[0.0, 0.0, 0.0, 1.0, \"junk\"]",
        "{ a = 1 }",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.push(format!("\"{}\"", "y".repeat(100_000)));
    v
}

/// A coupled run of two steps that writes almost nothing.
const RUN_BASE: &str = r#"[geometry]
nx = 40
ny = 16
nz = 16
duct = "square"
neck = "finite"
neck_radius = 3.0
neck_length = 10
[fluid]
tau = 0.7
body_force = [5e-4, 0, 0]
[run]
max_steps = 2
sample_interval = 1
check_interval = 1
checkpoint_interval = 0
stuck_time = 10.0
[container]
radius = 2.0
faces = 80
release_distance = 5.0
[output]
vtk = false
plots = false
"#;

const RUN_KEYS: [(&str, &str); 38] = [
    ("geometry", "nx"),
    ("geometry", "ny"),
    ("geometry", "nz"),
    ("geometry", "duct"),
    ("geometry", "width"),
    ("geometry", "neck"),
    ("geometry", "neck_radius"),
    ("geometry", "neck_length"),
    ("geometry", "neck_entry"),
    ("geometry", "wall_velocity"),
    ("geometry", "walls"),
    ("fluid", "tau"),
    ("fluid", "collision"),
    ("fluid", "lambda"),
    ("fluid", "body_force"),
    ("fluid", "precision"),
    ("fluid", "pattern"),
    ("run", "max_steps"),
    ("run", "sample_interval"),
    ("run", "check_interval"),
    ("run", "steady_tolerance"),
    ("run", "threads"),
    ("run", "stuck_advance"),
    ("run", "stuck_time"),
    ("container", "radius"),
    ("container", "faces"),
    ("container", "kappa_s"),
    ("container", "kappa_b"),
    ("container", "law"),
    ("container", "bending"),
    ("container", "position"),
    ("container", "release_distance"),
    ("container", "kernel"),
    ("container", "external_force"),
    ("container", "wall_range"),
    ("container", "wall_stiffness"),
    ("container", "wall_contact"),
    ("container", "volume_control_time"),
];

/// Sets `table.key = value` in a config text (replacing the line, or adding it to the table).
fn set(text: &str, table: &str, key: &str, value: &str) -> String {
    let mut out = String::new();
    let mut in_table = false;
    let mut done = false;
    for line in text.lines() {
        if line.starts_with('[') {
            if in_table && !done {
                out.push_str(&format!("{key} = {value}\n"));
                done = true;
            }
            in_table = line == format!("[{table}]");
        }
        if in_table && line.split('=').next().map(str::trim) == Some(key) {
            out.push_str(&format!("{key} = {value}\n"));
            done = true;
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    if !done {
        if !in_table {
            out.push_str(&format!("[{table}]\n"));
        }
        out.push_str(&format!("{key} = {value}\n"));
    }
    out
}

/// Whether a run's step count stays small (the fuzz never starts a long run).
fn short_run(key: &str, value: &str) -> bool {
    key != "max_steps" || value.parse::<i64>().map_or(true, |n| n <= 100)
}

fn names_a_config_key(stderr: &str, key: &str) -> bool {
    stderr.contains(key)
        || ["geometry", "fluid.", "run.", "output.", "container"]
            .iter()
            .any(|t| stderr.contains(t))
}

#[test]
fn fuzzed_run_configs_exit_cleanly_naming_the_key() {
    let d = tmp("fuzz", "run");
    let values = toml_values();
    let mut rng = Rng(0x5EED_0001);
    let mut refused = 0;
    for case in 0..150 {
        let mut text = RUN_BASE.to_string();
        let mut keys = Vec::new();
        for _ in 0..1 + rng.below(2) {
            let (table, key) = *rng.pick(&RUN_KEYS);
            let value = rng.pick(&values).clone();
            if !short_run(key, &value) {
                continue;
            }
            text = set(&text, table, key, &value);
            keys.push(key);
        }
        if rng.below(10) == 0 {
            // A line dropped (a required key missing, or a table header).
            let lines: Vec<&str> = text.lines().collect();
            let drop = rng.below(lines.len());
            text = lines
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != drop)
                .map(|(_, l)| format!("{l}\n"))
                .collect();
        }
        let cfg = d.join("case.toml");
        std::fs::write(&cfg, &text).unwrap();
        let r = run_in(
            &d,
            &["run", cfg.to_str().unwrap(), "--out", "out", "--force"],
        );
        let what = format!("case {case} ({keys:?}):\n{}", &text[..text.len().min(2000)]);
        r.ended_cleanly(&what);
        if r.code == Some(2) {
            refused += 1;
            assert!(
                keys.iter().any(|k| names_a_config_key(&r.stderr, k))
                    || names_a_config_key(&r.stderr, "geometry"),
                "{what}\n{}",
                r.stderr
            );
            assert!(r.stderr.len() < 10_000, "{what}: {} bytes", r.stderr.len());
        }
    }
    assert!(
        refused > 50,
        "only {refused} refusals: the mutations are too mild"
    );
    assert_children_within_budget();
}

/// The largest resident set of any child so far stays within the budget it was given, plus
/// what the binary itself occupies.
fn assert_children_within_budget() {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: getrusage only fills the struct it is given.
        let mut u: libc::rusage = unsafe { std::mem::zeroed() };
        assert_eq!(unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) }, 0);
        let peak = u.ru_maxrss as u64 * 1024;
        let allowed = common::BUDGET_BYTES + (128 << 20);
        assert!(
            peak <= allowed,
            "a child used {peak} bytes, more than its budget allows ({allowed})"
        );
    }
}

#[test]
fn fuzzed_sweep_files_exit_cleanly_naming_the_key() {
    let d = tmp("fuzz", "sweep");
    let values = toml_values();
    let keys = [
        "fluid.tau",
        "fluid.body_force[0]",
        "fluid.body_force[2]",
        "fluid.body_force[3]",
        "container.position[1000000000]",
        "container.position[1]",
        "container.radius",
        "geometry.nx",
        "geometry.neck_length",
        "run.threads",
        "run.max_steps",
        "d/R0",
        "nope.key",
        "fluid",
        "fluid.tau[",
        "fluid.body_force[-1]",
    ];
    let fields = ["values", "from", "to", "steps", "scale", "name", "via"];
    let mut rng = Rng(0x5EED_0002);
    for case in 0..100 {
        let most = if rng.below(4) == 0 { 9 } else { 2 };
        let n_axes = 1 + rng.below(most);
        let mut text = String::new();
        if rng.below(3) == 0 {
            text.push_str(&format!("mode = {}\n", rng.pick(&values)));
        }
        for a in 0..n_axes {
            text.push_str(&format!("[[axis]]\nkey = \"{}\"\n", rng.pick(&keys)));
            match rng.below(3) {
                0 => text.push_str("values = [0.7, 0.8]\n"),
                1 => text.push_str(&format!(
                    "from = 0.6\nto = 0.9\nsteps = {}\n",
                    rng.pick(&["2", "256", "10000", "10001", "0", "18446744073709551615"])
                )),
                _ => {
                    let f = rng.pick(&fields);
                    text.push_str(&format!("{f} = {}\n", rng.pick(&values)));
                }
            }
            if a == 0 && rng.below(5) == 0 {
                let many: Vec<String> = (0..10_001).map(|i| format!("{i}")).collect();
                text.push_str(&format!(
                    "# long\n[axis.x]\nvalues = [{}]\n",
                    many.join(",")
                ));
            }
        }
        text.push_str(SWEEP_BASE);
        if rng.below(4) == 0 {
            let (t, k) = *rng.pick(&RUN_KEYS);
            text.push_str(&format!("[base.{t}.extra]\n{k} = {}\n", rng.pick(&values)));
        }
        let f = d.join("case.toml");
        std::fs::write(&f, &text).unwrap();
        let r = run_in(
            &d,
            &["sweep", f.to_str().unwrap(), "--out", "sw", "--check"],
        );
        let what = format!("case {case}:\n{}", &text[..text.len().min(1500)]);
        r.ended_cleanly(&what);
        if r.code == Some(2) {
            assert!(
                r.stderr.contains("invalid sweep: ") || r.stderr.contains("invalid point ("),
                "{what}\n{}",
                r.stderr
            );
            assert!(r.stderr.len() < 10_000, "{what}: {} bytes", r.stderr.len());
        }
    }
}

/// Mutates one whitespace-separated token of `text`, or truncates or repeats a line.
fn mutate_mesh(text: &str, rng: &mut Rng) -> String {
    let tokens = [
        "18446744073709551615",
        "1000000000000",
        "4294967296",
        "-1",
        "0",
        "3",
        "4",
        "nan",
        "inf",
        "1e308",
        "x",
        "",
    ];
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let i = rng.below(lines.len().min(40));
    match rng.below(4) {
        0 => lines.truncate(i.max(1)),
        1 => {
            let l = lines[i].clone();
            lines.insert(i, l);
        }
        _ => {
            let mut toks: Vec<String> = lines[i].split_whitespace().map(str::to_string).collect();
            if !toks.is_empty() {
                let k = rng.below(toks.len());
                toks[k] = rng.pick(&tokens).to_string();
            }
            lines[i] = toks.join(" ");
        }
    }
    lines.join("\n") + "\n"
}

#[test]
fn fuzzed_meshes_and_mesh_flags_exit_cleanly() {
    let d = tmp("fuzz", "mesh");
    for ext in ["off", "obj", "vtp", "stl"] {
        let r = run_in(
            &d,
            &["mesh", "--faces", "80", "--out", &format!("ref.{ext}")],
        );
        assert_eq!(r.code, Some(0), "{}", r.stderr);
    }
    let mut rng = Rng(0x5EED_0003);
    for case in 0..80 {
        let ext = *rng.pick(&["off", "obj", "vtp", "stl"]);
        let good = std::fs::read_to_string(d.join(format!("ref.{ext}"))).unwrap();
        let mut text = mutate_mesh(&good, &mut rng);
        if rng.below(2) == 0 {
            text = mutate_mesh(&text, &mut rng);
        }
        let name = format!("case.{ext}");
        std::fs::write(d.join(&name), &text).unwrap();
        let reference = format!("ref.{ext}");
        let r = run_in(&d, &["energy", "--mesh", &name, "--reference", &reference]);
        let what = format!("case {case} ({ext}):\n{}", &text[..text.len().min(600)]);
        r.ended_cleanly(&what);
        if r.code == Some(2) {
            assert!(r.stderr.contains(&name), "{what}\n{}", r.stderr);
        }
        let r = run_in(&d, &["energy", "--mesh", &reference, "--reference", &name]);
        r.ended_cleanly(&what);
    }
    for case in 0..40 {
        let faces = *rng.pick(&[
            "80",
            "320",
            "0",
            "-1",
            "21",
            "2000000000",
            "18446744073709551616",
            "nan",
        ]);
        let radius = *rng.pick(&["8", "1e-300", "1e308", "-1", "0", "nan", "inf", "1e12"]);
        let relax = *rng.pick(&["0", "2", "100001", "-1", "x"]);
        let shape = *rng.pick(&["sphere", "rbc", "cube"]);
        let out = *rng.pick(&[
            "a.obj",
            "a.off",
            "a.vtp",
            "a.stl",
            "a.txt",
            "no/such/dir/a.obj",
        ]);
        let args = [
            "mesh", "--faces", faces, "--radius", radius, "--relax", relax, "--shape", shape,
            "--out", out,
        ];
        let r = run_in(&d, &args);
        let what = format!("mesh case {case}: {}", args.join(" "));
        r.ended_cleanly(&what);
        if r.code == Some(2) {
            assert!(
                r.stderr.contains("--") || r.stderr.contains(out),
                "{what}\n{}",
                r.stderr
            );
        }
    }
}

#[test]
fn fuzzed_theory_arguments_exit_2_naming_the_flag() {
    let d = tmp("fuzz", "theory");
    let numbers = [
        "0",
        "-1",
        "1e-300",
        "1e300",
        "-1e300",
        "nan",
        "inf",
        "-inf",
        "1e-20",
        "1e-12",
        "x",
        "1um",
        "8pN",
        "0.5",
        "1e308",
        "18446744073709551615",
    ];
    let ranges = [
        "0.1:0.9:3",
        "0:1:5",
        "0.1:0.9:18446744073709551615",
        "0.9:0.1:3",
        "nan:1:3",
        "0.1:0.9:1",
        "0.2:0.3:2",
        "1e-300:0.5:3",
        "a:b:c",
    ];
    let commands: [(&str, &[&str]); 8] = [
        (
            "energy",
            &[
                "--r0",
                "--d",
                "--ratio",
                "--l",
                "--kappa-a",
                "--kappa-b",
                "--points",
            ],
        ),
        (
            "barrier",
            &["--r0", "--ratios", "--lengths", "--kappa-a", "--model"],
        ),
        (
            "trajectory",
            &[
                "--r0",
                "--d",
                "--l",
                "--force",
                "--eta",
                "--mass",
                "--rtol",
                "--kappa-b",
            ],
        ),
        (
            "critical",
            &[
                "--r0",
                "--d",
                "--l",
                "--force",
                "--ratios",
                "--kappa-b",
                "--eta",
            ],
        ),
        ("phase", &["--ratios", "--force", "--kappa-a", "--l", "--d"]),
        (
            "spine",
            &[
                "--r0",
                "--neck-min",
                "--neck-max",
                "--n",
                "--l",
                "--motor-max",
            ],
        ),
        ("units", &["--nu", "--cs", "--rho", "--tau"]),
        ("energy", &["--max-seconds", "--convention", "--model"]),
    ];
    let mut rng = Rng(0x5EED_0004);
    for case in 0..120 {
        let (cmd, flags) = *rng.pick(&commands);
        let mut args: Vec<String> = if cmd == "units" {
            vec![
                "units".into(),
                "--nu".into(),
                "1e-6".into(),
                "--cs".into(),
                "27.8".into(),
            ]
        } else {
            vec!["theory".into(), cmd.into()]
        };
        match cmd {
            "trajectory" => args.extend(["--force".into(), "8pN".into()]),
            // The overdamped searches: quick, so that the cases stay seconds in all (the
            // inertial ones are bounded by --max-seconds, tested in bad_input.rs).
            "critical" | "spine" => args.extend(["--dynamics".into(), "overdamped".into()]),
            "phase" => args.extend([
                "--out".into(),
                "ph".into(),
                "--ratios".into(),
                "0.2:0.4:3".into(),
            ]),
            _ => {}
        }
        for _ in 0..1 + rng.below(2) {
            let flag = *rng.pick(flags);
            let value = match flag {
                "--ratios" => rng.pick(&ranges).to_string(),
                "--model" => rng.pick(&["capsule", "vesicle", "other"]).to_string(),
                "--convention" => rng.pick(&["half", "standard", "x"]).to_string(),
                "--lengths" => rng
                    .pick(&["0,1um", "1e300", "nan,inf", "-1", ""])
                    .to_string(),
                _ => rng.pick(&numbers).to_string(),
            };
            args.push(flag.into());
            args.push(value);
        }
        if cmd != "units" {
            args.extend(["--max-seconds".into(), "20".into()]);
        }
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let t = std::time::Instant::now();
        let r = run_in(&d, &argv);
        let what = format!("case {case}: {}", args.join(" "));
        r.ended_cleanly(&what);
        assert!(t.elapsed().as_secs() < 25, "{what}: too slow");
        if r.code == Some(2) {
            assert!(r.stderr.contains("--"), "{what}\n{}", r.stderr);
        } else {
            assert!(!r.stdout.contains("NaN"), "{what}: {}", r.stdout);
        }
    }
}
