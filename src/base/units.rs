//! Lengths written with their unit ("5.3cm", "53 mm", "0.053m", "2in"), as scene files and
//! `umbra marker --size` accept them. umbra's lengths are metres: a unit-less number in a scene
//! file is metres, and a string names its unit, so that a size measured with a ruler in
//! millimetres is written as it was read instead of converted by hand (the usual source of a
//! factor-1000 slip).

/// The units a length may carry and their size in metres.
const UNITS: &[(&str, f64)] = &[("mm", 1e-3), ("cm", 1e-2), ("m", 1.0), ("in", 0.0254)];

/// A length with its unit, in metres. A number without a unit is refused here (say which unit
/// was meant); the scene file takes bare numbers as metres before it comes to text.
pub fn parse_length_m(text: &str) -> Result<f64, String> {
    let t = text.trim();
    // The unit is the trailing letters, so that "1e-3m" keeps its exponent.
    let number = t.trim_end_matches(|c: char| c.is_ascii_alphabetic());
    let (number, unit) = (number.trim(), &t[number.len()..]);
    let value: f64 =
        number.parse().map_err(|_| format!("{text:?} is not a length (e.g. \"5.3cm\", \"53mm\", \"0.053m\")"))?;
    if unit.is_empty() {
        return Err(format!("{text:?} has no unit: write e.g. \"5.3cm\" or \"53mm\""));
    }
    let scale = UNITS
        .iter()
        .find(|(name, _)| unit.eq_ignore_ascii_case(name))
        .map(|&(_, scale)| scale)
        .ok_or_else(|| format!("unknown unit {unit:?} in {text:?} (mm, cm, m or in)"))?;
    let metres = value * scale;
    if !metres.is_finite() {
        return Err(format!("{text:?} is not a finite length"));
    }
    Ok(metres)
}

/// A length in metres as people read it: "5.3 cm", "12 mm", "1.2 m".
pub fn describe_length(metres: f64) -> String {
    let trim = |v: f64| {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    let a = metres.abs();
    if a >= 1.0 {
        format!("{} m", trim(metres))
    } else if a >= 0.01 {
        format!("{} cm", trim(metres * 100.0))
    } else {
        format!("{} mm", trim(metres * 1000.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_read_in_every_unit() {
        let close = |text: &str, m: f64| {
            let got = parse_length_m(text).unwrap();
            assert!((got - m).abs() < 1e-12, "{text}: {got} m, expected {m} m");
        };
        close("5.3cm", 0.053);
        close(" 53 mm", 0.053);
        close("0.053m", 0.053);
        close("2in", 0.0508);
        close("5.3CM", 0.053);
        close("1e-3m", 0.001);
        close("-1cm", -0.01); // the sign is the caller's to judge (a position may be negative)
        assert!(parse_length_m("53").unwrap_err().contains("no unit"));
        assert!(parse_length_m("5ft").unwrap_err().contains("unknown unit"));
        assert!(parse_length_m("cm").unwrap_err().contains("not a length"));
        assert!(parse_length_m("1e999m").unwrap_err().contains("finite"));
    }

    #[test]
    fn lengths_are_described_in_a_readable_unit() {
        assert_eq!(describe_length(0.053), "5.3 cm");
        assert_eq!(describe_length(0.005), "5 mm");
        assert_eq!(describe_length(53.0), "53 m");
    }
}
