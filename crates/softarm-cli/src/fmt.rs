//! Number and text formatting shared by every command.
//!
//! Numbers are written with the shortest decimal form that parses back to the same `f64`
//! (Rust's `{}` / `{:e}`, both shortest round-trip): plain notation for magnitudes in
//! [1e-5, 1e16), exponent notation otherwise, so that nothing is ever truncated and no line holds
//! hundreds of zeros.

use std::fmt::Write;

/// Appends `x` in shortest round-trip form (`NaN`, `inf`, `-inf` for non-finite values).
pub fn push_f64(out: &mut String, x: f64) {
    let a = x.abs();
    // Writing into a String cannot fail.
    let _ = if x == 0.0 || !x.is_finite() || (1e-5..1e16).contains(&a) {
        write!(out, "{x}")
    } else {
        write!(out, "{x:e}")
    };
}

/// `x` in shortest round-trip form.
pub fn f64_str(x: f64) -> String {
    let mut s = String::new();
    push_f64(&mut s, x);
    s
}

/// Appends `x` as a JSON number (`null` when not finite: JSON has no NaN or infinity).
pub fn push_json_f64(out: &mut String, x: f64) {
    if x.is_finite() {
        push_f64(out, x);
    } else {
        out.push_str("null");
    }
}

/// Appends a CSV field, quoted (RFC 4180) when it holds a comma, a quote or a line break.
pub fn push_csv_text(out: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        out.push('"');
        out.push_str(&s.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(s);
    }
}

/// Appends a JSON string literal.
pub fn push_json_text(out: &mut String, s: &str) {
    out.push('"');
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_exactly() {
        for x in [
            0.0,
            -0.0,
            1.0,
            0.1 + 0.2,
            1e-5,
            9.999999999999999e-6,
            1.2345678901234567e-300,
            f64::MAX,
            f64::MIN_POSITIVE,
            -123456.789,
            1e16,
            5e-324,
        ] {
            let s = f64_str(x);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
            assert!(s.len() <= 24, "{s}");
        }
    }

    #[test]
    fn csv_and_json_text_are_escaped() {
        let mut s = String::new();
        push_csv_text(&mut s, "a, \"b\"");
        assert_eq!(s, "\"a, \"\"b\"\"\"");
        let mut j = String::new();
        push_json_text(&mut j, "x\"y\\\n\u{1}");
        assert_eq!(j, "\"x\\\"y\\\\\\n\\u0001\"");
        let mut n = String::new();
        push_json_f64(&mut n, f64::NAN);
        assert_eq!(n, "null");
    }
}
