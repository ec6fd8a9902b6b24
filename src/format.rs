//! Number formatting for people: labels, tick marks, progress and summary lines.

/// Compact number formatting for labels: six significant digits, trailing zeros trimmed.
pub fn number(v: f64) -> String {
    significant(v, 6, 1e-3)
}

/// `digits` significant digits, trailing zeros trimmed; scientific outside [small, 1e4).
pub fn significant(v: f64, digits: usize, small: f64) -> String {
    if v == 0.0 {
        return "0".into();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trims_and_switches_to_scientific() {
        assert_eq!(number(0.5), "0.5");
        assert_eq!(number(2.0), "2");
        assert_eq!(number(6.283185307179586e-4), "6.28319e-4");
        assert_eq!(number(25.0), "25");
        assert_eq!(number(0.0), "0");
    }
}
