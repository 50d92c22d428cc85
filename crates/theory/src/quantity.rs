//! Quantities written as a number with an optional SI prefix and unit, as on a command line:
//! `1um`, `2pN`, `4e-19J`, `1e-5J/m2`, `12.6fg`, `inf`.
//!
//! A bare number is taken as SI. The prefixes are `f p n u µ μ m c k M G`.
//!
//! ```
//! use squeeze_theory::quantity;
//!
//! assert_eq!(quantity::length("1um").unwrap(), 1e-6);
//! assert_eq!(quantity::length("2").unwrap(), 2.0);
//! assert!(quantity::length("inf").unwrap().is_infinite());
//! assert!(quantity::length("2pN").is_err());
//! ```

/// The SI prefixes a unit may carry, with their factors.
pub const PREFIXES: [(&str, f64); 11] = [
    ("f", 1e-15),
    ("p", 1e-12),
    ("n", 1e-9),
    ("u", 1e-6),
    ("µ", 1e-6),
    ("μ", 1e-6),
    ("m", 1e-3),
    ("c", 1e-2),
    ("k", 1e3),
    ("M", 1e6),
    ("G", 1e9),
];

/// Why a quantity did not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum QuantityError {
    /// No leading number.
    #[error("'{input}' is not a number (expected e.g. 1.5, 2e-6 or 2{unit})")]
    NotANumber {
        /// The text, trimmed.
        input: String,
        /// The first allowed unit, for the example.
        unit: String,
    },
    /// A number that is not finite (`nan`, `1e400`, `-inf`).
    #[error("'{0}' is not a finite number")]
    NotFinite(String),
    /// A unit that is none of the allowed ones with an allowed prefix.
    #[error(
        "unknown unit '{unit}' in '{input}' (allowed: {allowed} with an optional prefix f p n u m c k M G)"
    )]
    UnknownUnit {
        /// The unit as written.
        unit: String,
        /// The text, trimmed.
        input: String,
        /// The allowed units, comma separated.
        allowed: String,
    },
}

/// Parses `value[prefix][unit]`, where `unit` is one of `units` (SI spellings) and `prefix` one
/// of [`PREFIXES`]; a bare number is returned as it is, `inf` or `infinity` (any case) is
/// infinite.
///
/// ```
/// use squeeze_theory::quantity::parse;
///
/// assert_eq!(parse("3mN", &["N"]).unwrap(), 3e-3);
/// assert_eq!(parse("1e5J/m2", &["J/m2", "N/m"]).unwrap(), 1e5);
/// assert!(parse("1e5xN", &["N"]).is_err());
/// ```
pub fn parse(s: &str, units: &[&str]) -> Result<f64, QuantityError> {
    let s = s.trim();
    if s.eq_ignore_ascii_case("inf") || s.eq_ignore_ascii_case("infinity") {
        return Ok(f64::INFINITY);
    }
    let not_a_number = || QuantityError::NotANumber {
        input: s.to_string(),
        unit: units.first().copied().unwrap_or("").to_string(),
    };
    // Longest leading part that is a number.
    let split = (1..=s.len())
        .rev()
        .find(|&i| s.is_char_boundary(i) && s[..i].parse::<f64>().is_ok())
        .ok_or_else(not_a_number)?;
    let v: f64 = s[..split].parse().map_err(|_| not_a_number())?;
    if !v.is_finite() {
        return Err(QuantityError::NotFinite(s.to_string()));
    }
    let unit = s[split..].trim();
    if unit.is_empty() {
        return Ok(v);
    }
    for u in units {
        if unit == *u {
            return Ok(v);
        }
        if let Some(pre) = unit.strip_suffix(u) {
            if let Some((_, f)) = PREFIXES.iter().find(|(p, _)| *p == pre) {
                return Ok(v * f);
            }
        }
    }
    Err(QuantityError::UnknownUnit {
        unit: unit.to_string(),
        input: s.to_string(),
        allowed: units.join(", "),
    })
}

/// A length (m).
pub fn length(s: &str) -> Result<f64, QuantityError> {
    parse(s, &["m"])
}

/// A force (N).
pub fn force(s: &str) -> Result<f64, QuantityError> {
    parse(s, &["N"])
}

/// An energy or a bending modulus (J).
pub fn energy(s: &str) -> Result<f64, QuantityError> {
    parse(s, &["J"])
}

/// A surface modulus or tension (J/m^2, written `J/m2`, `J/m^2` or `N/m`).
pub fn surface_modulus(s: &str) -> Result<f64, QuantityError> {
    parse(s, &["J/m2", "J/m^2", "N/m"])
}

/// A mass (kg): `kg`, or grams with any prefix (`12.6fg`).
pub fn mass(s: &str) -> Result<f64, QuantityError> {
    parse(s, &["kg"]).or_else(|_| parse(s, &["g"]).map(|v| v * 1e-3))
}

/// A dynamic viscosity (Pa s, written `Pa.s`, `Pas`, `Pa s` or `Pa*s`).
pub fn viscosity(s: &str) -> Result<f64, QuantityError> {
    parse(s, &["Pa.s", "Pas", "Pa s", "Pa*s"])
}

/// A kinematic viscosity (m^2/s, written `m2/s` or `m^2/s`).
pub fn kinematic_viscosity(s: &str) -> Result<f64, QuantityError> {
    parse(s, &["m2/s", "m^2/s"])
}

/// A speed (m/s).
pub fn speed(s: &str) -> Result<f64, QuantityError> {
    parse(s, &["m/s"])
}

/// A density (kg/m^3, written `kg/m3` or `kg/m^3`).
pub fn density(s: &str) -> Result<f64, QuantityError> {
    parse(s, &["kg/m3", "kg/m^3"])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantities_parse_with_prefixes() {
        assert_eq!(length("1um").unwrap(), 1e-6);
        assert_eq!(length("1e-6").unwrap(), 1e-6);
        assert_eq!(length("2m").unwrap(), 2.0);
        assert_eq!(length("3mm").unwrap(), 3e-3);
        assert!((length(" 5 nm ").unwrap() - 5e-9).abs() < 1e-24);
        assert!((length("0.2µm").unwrap() - 0.2e-6).abs() < 1e-22);
        assert!((length("0.2μm").unwrap() - 0.2e-6).abs() < 1e-22);
        assert!(length("inf").unwrap().is_infinite());
        assert!(length("Infinity").unwrap().is_infinite());
        assert!((force("2pN").unwrap() - 2e-12).abs() < 1e-27);
        assert!((energy("4e-19J").unwrap() - 4e-19).abs() < 1e-34);
        assert_eq!(surface_modulus("1e5J/m2").unwrap(), 1e5);
        assert_eq!(surface_modulus("1e5J/m^2").unwrap(), 1e5);
        assert!((surface_modulus("10mN/m").unwrap() - 1e-2).abs() < 1e-17);
        assert!((mass("12.6fg").unwrap() - 12.6e-18).abs() < 1e-30);
        assert_eq!(mass("2kg").unwrap(), 2.0);
        assert_eq!(viscosity("1e-3Pa s").unwrap(), 1e-3);
        assert_eq!(kinematic_viscosity("1m2/s").unwrap(), 1.0);
        assert_eq!(speed("1.5km/s").unwrap(), 1.5e3);
        assert_eq!(density("1kg/m3").unwrap(), 1.0);
    }

    #[test]
    fn bad_quantities_say_why() {
        assert_eq!(
            length("abc").unwrap_err().to_string(),
            "'abc' is not a number (expected e.g. 1.5, 2e-6 or 2m)"
        );
        assert_eq!(
            length("2e400").unwrap_err(),
            QuantityError::NotFinite("2e400".into())
        );
        assert!(matches!(length("nan"), Err(QuantityError::NotFinite(_))));
        assert_eq!(
            length("2pN").unwrap_err().to_string(),
            "unknown unit 'pN' in '2pN' (allowed: m with an optional prefix f p n u m c k M G)"
        );
        assert!(force("1e5xN").is_err());
        // A prefix alone is no unit.
        assert!(force("1p").is_err());
    }
}
