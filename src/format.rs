//! Number formatting for people: labels, tick marks, progress and summary lines.

/// A value as it reads back exactly (the shortest round-trip digits), in scientific
/// notation where plain decimals would run long: 1e-52, not 0.000…0001. For messages that
/// quote an input, or a value where something happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exact(pub f64);

impl std::fmt::Display for Exact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Debug is the round-trip form, scientific below 1e-4 and from 1e16 on.
        let s = format!("{:?}", self.0);
        f.write_str(s.strip_suffix(".0").unwrap_or(&s))
    }
}

/// Compact number formatting for labels: six significant digits, trailing zeros trimmed.
pub fn number(v: f64) -> String {
    significant(v, 6, 1e-3)
}

/// `digits` significant digits, trailing zeros trimmed; scientific outside [small, 1e4).
pub fn significant(v: f64, digits: usize, small: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        // An input far outside its range can make a derived number overflow: say so.
        return v.to_string();
    }
    if v.abs() >= small && v.abs() < 1e4 {
        let decimals = (digits as i32 - 1 - v.abs().log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{:.*e}", digits - 1, v);
        let (mantissa, exponent) = s.split_once('e').expect("scientific format");
        let mantissa = if mantissa.contains('.') {
            mantissa.trim_end_matches('0').trim_end_matches('.')
        } else {
            mantissa
        };
        format!("{mantissa}e{exponent}")
    }
}

/// The engineering prefix for values of size `magnitude` in `unit`: (the factor to
/// divide by, the prefixed unit). Forces are always in nN and densities in m⁻² always
/// per µm², as adhesion forces and ligand densities are quoted; units that take no prefix
/// stay as they are.
pub fn prefixed(unit: &str, magnitude: f64) -> (f64, String) {
    match unit {
        "m⁻²" => return (1e12, "µm⁻²".into()),
        "N" => return (1e-9, "nN".into()),
        _ => {}
    }
    let prefixable = matches!(unit, "N" | "Pa" | "m" | "N/m" | "N/m²");
    if !(prefixable && magnitude.is_finite() && magnitude > 0.0) {
        return (1.0, unit.into());
    }
    const PREFIXES: [(i32, &str); 9] = [
        (-15, "f"),
        (-12, "p"),
        (-9, "n"),
        (-6, "µ"),
        (-3, "m"),
        (0, ""),
        (3, "k"),
        (6, "M"),
        (9, "G"),
    ];
    // Lengths are quoted in m, µm or nm, never km.
    let top = if unit == "m" { 0 } else { 9 };
    let exponent = ((magnitude.log10() / 3.0).floor() as i32 * 3).clamp(-15, top);
    let prefix = PREFIXES
        .iter()
        .find(|(e, _)| *e == exponent)
        .map_or("", |(_, p)| p);
    (10f64.powi(exponent), format!("{prefix}{unit}"))
}

/// `value` in `unit` with its engineering prefix: "0.118021 nN", "1.88 MPa".
pub fn with_unit(value: f64, unit: &str) -> String {
    let (factor, unit) = prefixed(unit, value.abs());
    format!("{} {unit}", number(value / factor))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_values_read_back_and_stay_short() {
        for v in [
            1e-52,
            -1.3e-8,
            3.0,
            0.5,
            24.999999999999996,
            2e17,
            1e-4,
            123456.0,
        ] {
            let s = Exact(v).to_string();
            assert_eq!(s.parse::<f64>().unwrap(), v, "{s}");
            assert!(s.len() <= 18, "{s}");
        }
        assert_eq!(Exact(1e-52).to_string(), "1e-52");
        assert_eq!(Exact(3.0).to_string(), "3");
        assert_eq!(Exact(0.35).to_string(), "0.35");
    }

    #[test]
    fn engineering_prefixes() {
        assert_eq!(with_unit(1.18e-10, "N"), "0.118 nN");
        assert_eq!(with_unit(6.5e-11, "N"), "0.065 nN");
        assert_eq!(with_unit(1.88e6, "Pa"), "1.88 MPa");
        assert_eq!(with_unit(2.5e-8, "m"), "25 nm");
        assert_eq!(with_unit(1e17, "m⁻²"), "1e5 µm⁻²");
        assert_eq!(with_unit(0.1, "N/m"), "100 mN/m");
        assert_eq!(with_unit(1.17e-52, "N m⁵"), "1.17e-52 N m⁵");
        assert_eq!(with_unit(3.0, "m"), "3 m");
        assert_eq!(with_unit(3000.0, "m"), "3000 m");
    }

    #[test]
    fn trims_and_switches_to_scientific() {
        assert_eq!(number(0.5), "0.5");
        assert_eq!(number(2.0), "2");
        assert_eq!(number(6.283185307179586e-4), "6.28319e-4");
        assert_eq!(number(25.0), "25");
        assert_eq!(number(0.0), "0");
    }

    #[test]
    fn overflowed_numbers_are_said_not_panicked_on() {
        assert_eq!(number(f64::INFINITY), "inf");
        assert_eq!(significant(f64::NEG_INFINITY, 4, 1e-3), "-inf");
        assert_eq!(number(f64::NAN), "NaN");
        assert!(with_unit(f64::INFINITY, "N").starts_with("inf"));
    }
}
