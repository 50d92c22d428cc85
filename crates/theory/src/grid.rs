//! Evenly spaced values: [`linspace`], and [`Grid`], the `from:to:n` of a table's or a phase
//! diagram's axis as written on a command line.

use serde::Serialize;
use std::fmt;

/// Largest number of values of a [`Grid`] (each value is a row of a table, and in a phase
/// diagram a root search).
pub const MAX_COUNT: usize = 10_000;

/// `n` evenly spaced values from `from` to `to`, both included; one value is `from`, none an
/// empty list.
///
/// ```
/// use squeeze_theory::grid::linspace;
///
/// assert_eq!(linspace(0.0, 1.0, 5), [0.0, 0.25, 0.5, 0.75, 1.0]);
/// assert_eq!(linspace(2.0, 3.0, 1), [2.0]);
/// ```
pub fn linspace(from: f64, to: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![from];
    }
    (0..n)
        .map(|i| from + (to - from) * i as f64 / (n - 1) as f64)
        .collect()
}

/// `n` evenly spaced values from `from` to `to`, both included, written `from:to:n`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Grid {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values.
    pub n: usize,
}

/// Why a `from:to:n` did not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GridError {
    /// Not three fields separated by `:`.
    #[error("'{0}': expected from:to:n, e.g. 0.1:0.9:33")]
    Shape(String),
    /// `from` or `to` is no number.
    #[error("'{0}' is not a number")]
    NotANumber(String),
    /// `n` is no count.
    #[error("'{0}' is not a count")]
    NotACount(String),
    /// `from >= to`, `n < 2` or a bound that is not finite.
    #[error("'{0}': need from < to and n >= 2")]
    Empty(String),
    /// More than [`MAX_COUNT`] values.
    #[error("'{input}': n = {n} is out of range: allowed [2, {MAX_COUNT}]")]
    TooMany {
        /// The text.
        input: String,
        /// The count asked for.
        n: usize,
    },
}

impl Grid {
    /// A grid of `n` values from `from` to `to`.
    pub fn new(from: f64, to: f64, n: usize) -> Self {
        Grid { from, to, n }
    }

    /// Parses `from:to:n`: finite `from < to` and `2 <= n <=` [`MAX_COUNT`].
    ///
    /// ```
    /// use squeeze_theory::grid::Grid;
    ///
    /// let g = Grid::parse("0.1:0.9:33").unwrap();
    /// assert_eq!(g, Grid::new(0.1, 0.9, 33));
    /// assert_eq!(g.values().len(), 33);
    /// assert!(Grid::parse("0.5:0.2:3").is_err());
    /// ```
    pub fn parse(s: &str) -> Result<Grid, GridError> {
        let p: Vec<&str> = s.split(':').collect();
        if p.len() != 3 {
            return Err(GridError::Shape(s.to_string()));
        }
        let number = |t: &str| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| GridError::NotANumber(t.to_string()))
        };
        let from = number(p[0])?;
        let to = number(p[1])?;
        let n: usize = p[2]
            .trim()
            .parse()
            .map_err(|_| GridError::NotACount(p[2].to_string()))?;
        if n < 2 || !(from.is_finite() && to.is_finite()) || from >= to {
            return Err(GridError::Empty(s.to_string()));
        }
        if n > MAX_COUNT {
            return Err(GridError::TooMany {
                input: s.to_string(),
                n,
            });
        }
        Ok(Grid { from, to, n })
    }

    /// The values, [`linspace`]`(from, to, n)`.
    pub fn values(&self) -> Vec<f64> {
        linspace(self.from, self.to, self.n)
    }
}

impl std::str::FromStr for Grid {
    type Err = GridError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Grid::parse(s)
    }
}

impl fmt::Display for Grid {
    /// `from:to:n`, as parsed.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.from, self.to, self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linspace_includes_both_ends() {
        let v = linspace(0.1, 0.95, 35);
        assert_eq!(v.len(), 35);
        assert_eq!(v[0], 0.1);
        assert_eq!(v[34], 0.95);
        assert!(linspace(0.0, 1.0, 0).is_empty());
        let w = linspace(0.2, 0.6, 3);
        assert_eq!((w[0], w[2]), (0.2, 0.6));
        assert!((w[1] - 0.4).abs() < 1e-15);
    }

    #[test]
    fn grids_parse_and_print_back() {
        let g: Grid = " 0.2 : 0.8 : 4".parse().unwrap();
        assert_eq!(g, Grid::new(0.2, 0.8, 4));
        assert_eq!(g.to_string(), "0.2:0.8:4");
        assert_eq!(g.values().len(), 4);
        assert_eq!(
            Grid::parse("0.1:0.9:10001"),
            Err(GridError::TooMany {
                input: "0.1:0.9:10001".into(),
                n: 10001
            })
        );
        assert!(Grid::parse("0.1:0.9:10000").is_ok());
        assert_eq!(
            Grid::parse("0.1:0.9").unwrap_err().to_string(),
            "'0.1:0.9': expected from:to:n, e.g. 0.1:0.9:33"
        );
        assert_eq!(
            Grid::parse("a:0.9:3").unwrap_err().to_string(),
            "'a' is not a number"
        );
        assert_eq!(
            Grid::parse("0.1:0.9:-3").unwrap_err(),
            GridError::NotACount("-3".into())
        );
        assert_eq!(
            Grid::parse("0.1:0.9:1").unwrap_err(),
            GridError::Empty("0.1:0.9:1".into())
        );
        assert!(Grid::parse("0.1:inf:3").is_err());
        assert!(Grid::parse("0.5:0.5:3").is_err());
    }
}
