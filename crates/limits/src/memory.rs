//! The memory budget: every size taken from input (grid nodes, mesh faces, sweep points, table
//! rows, counts in file headers) is turned into an estimate of the bytes it needs and checked
//! here before anything is allocated, so that bad input ends with an error naming the key
//! instead of an aborted allocation.
//!
//! The budget is three quarters of the machine's memory: the smaller of `MemTotal` in
//! `/proc/meminfo` and the cgroup's limit (`memory.max`), or [`FALLBACK`] where neither can be
//! read. The environment variable `SQUEEZE_MEMORY_LIMIT` (bytes, or a number with `K`, `M`,
//! `G` or `T`) sets it instead.

use std::sync::OnceLock;

/// The budget where the machine's memory cannot be read.
pub const FALLBACK: u64 = 8 << 30;

/// The environment variable that sets the budget.
pub const ENV: &str = "SQUEEZE_MEMORY_LIMIT";

/// How many bytes one command may plan to use, and where that number comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Budget {
    pub bytes: u64,
    pub source: String,
}

/// A size beyond the budget (or one too large to count): names the key or flag.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LimitError {
    /// The config key or command-line flag that set the size.
    pub key: String,
    pub message: String,
}

impl std::fmt::Display for LimitError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.key, self.message)
    }
}

impl std::error::Error for LimitError {}

/// Parses `123`, `512K`, `1.5G`, `2T` (powers of 1024; a trailing `B`/`iB` is allowed).
pub fn parse_size(s: &str) -> Option<u64> {
    let t = s.trim();
    let t = t
        .strip_suffix("iB")
        .or_else(|| t.strip_suffix('B'))
        .unwrap_or(t);
    let (num, mult) = match t.chars().last()? {
        'k' | 'K' => (&t[..t.len() - 1], 1u64 << 10),
        'm' | 'M' => (&t[..t.len() - 1], 1 << 20),
        'g' | 'G' => (&t[..t.len() - 1], 1 << 30),
        't' | 'T' => (&t[..t.len() - 1], 1 << 40),
        _ => (t, 1),
    };
    let v: f64 = num.trim().parse().ok()?;
    let b = v * mult as f64;
    (1.0..1.8e19).contains(&b).then_some(b as u64)
}

fn meminfo_total() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}

fn cgroup_limit() -> Option<u64> {
    for p in [
        "/sys/fs/cgroup/memory.max",
        "/sys/fs/cgroup/memory/memory.limit_in_bytes",
    ] {
        if let Ok(t) = std::fs::read_to_string(p) {
            if let Ok(v) = t.trim().parse::<u64>() {
                return Some(v);
            }
        }
    }
    None
}

fn compute() -> Budget {
    if let Ok(v) = std::env::var(ENV) {
        if let Some(b) = parse_size(&v) {
            return Budget {
                bytes: b,
                source: format!("{ENV}={v}"),
            };
        }
    }
    let machine = match (meminfo_total(), cgroup_limit()) {
        (Some(m), Some(c)) if c < m => Some((c, "the cgroup's memory limit")),
        (Some(m), _) => Some((m, "MemTotal")),
        (None, Some(c)) => Some((c, "the cgroup's memory limit")),
        (None, None) => None,
    };
    match machine {
        Some((m, what)) => Budget {
            bytes: m / 4 * 3,
            source: format!("3/4 of {what}, {}", fmt_bytes(m)),
        },
        None => Budget {
            bytes: FALLBACK,
            source: "the fixed limit for machines whose memory cannot be read".into(),
        },
    }
}

/// The budget of this process (read once).
pub fn budget() -> &'static Budget {
    static B: OnceLock<Budget> = OnceLock::new();
    B.get_or_init(compute)
}

/// `1.5 GiB`, `320 MiB`, `12 KiB`, `100 B`.
pub fn fmt_bytes(b: u64) -> String {
    let units = [
        ("TiB", 1u64 << 40),
        ("GiB", 1 << 30),
        ("MiB", 1 << 20),
        ("KiB", 1 << 10),
    ];
    for (name, size) in units {
        if b >= size {
            return format!("{:.1} {name}", b as f64 / size as f64);
        }
    }
    format!("{b} B")
}

/// The product of `factors`, or None where it overflows a u64.
pub fn product(factors: impl IntoIterator<Item = u64>) -> Option<u64> {
    factors
        .into_iter()
        .try_fold(1u64, |acc, f| acc.checked_mul(f))
}

/// Checks an estimate of `bytes` (None: too large to count) for `what`, set by `key`, against
/// the budget.
pub fn check_bytes(key: &str, what: &str, bytes: Option<u64>) -> Result<(), LimitError> {
    check_bytes_within(budget(), key, what, bytes)
}

/// [`check_bytes`] against a given budget.
pub fn check_bytes_within(
    b: &Budget,
    key: &str,
    what: &str,
    bytes: Option<u64>,
) -> Result<(), LimitError> {
    let message = match bytes {
        Some(n) if n <= b.bytes => return Ok(()),
        Some(n) => format!(
            "{what} needs about {} of memory, more than the {} this machine allows ({}; {ENV} sets it); make it smaller",
            fmt_bytes(n),
            fmt_bytes(b.bytes),
            b.source
        ),
        None => format!(
            "{what} is too large to count (more than 2^64 bytes); this machine allows {}",
            fmt_bytes(b.bytes)
        ),
    };
    Err(LimitError {
        key: key.into(),
        message,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("123"), Some(123));
        assert_eq!(parse_size("2K"), Some(2048));
        assert_eq!(parse_size("1.5G"), Some(3 << 29));
        assert_eq!(parse_size("1GiB"), Some(1 << 30));
        assert_eq!(parse_size("junk"), None);
        assert_eq!(parse_size("-1"), None);
        assert_eq!(parse_size("1e300"), None);
    }

    #[test]
    fn checks_name_the_key() {
        let b = Budget {
            bytes: 1000,
            source: "test".into(),
        };
        assert!(check_bytes_within(&b, "k", "x", Some(1000)).is_ok());
        let e = check_bytes_within(&b, "geometry.nx", "the grid", Some(1001)).unwrap_err();
        assert_eq!(e.key, "geometry.nx");
        assert!(e.message.contains("the grid needs about"), "{e}");
        let e = check_bytes_within(&b, "k", "x", None).unwrap_err();
        assert!(e.message.contains("too large to count"), "{e}");
        assert_eq!(product([1u64 << 40, 1 << 30]), None);
        assert_eq!(product([3u64, 4]), Some(12));
        assert!(budget().bytes > 0);
    }
}
