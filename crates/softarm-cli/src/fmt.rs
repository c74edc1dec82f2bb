//! Number and text formatting shared by every command.
//!
//! Numbers are written with the shortest decimal form that parses back to the same `f64` (the
//! Żmij algorithm of the `zmij` crate, the one serde_json uses, so a number reads the same in CSV
//! and JSON output): plain notation for moderate magnitudes, exponent notation (`1.2345e-7`)
//! otherwise, so nothing is ever truncated and no line holds hundreds of zeros. A batch writes
//! ten numbers per row for millions of rows: about 220 instructions per 17-digit number
//! (callgrind), written straight into the output buffer.

/// Appends `x` in shortest round-trip form (`NaN`, `inf`, `-inf` for non-finite values).
pub fn push_f64(out: &mut Vec<u8>, x: f64) {
    if x.is_finite() {
        out.extend_from_slice(zmij::Buffer::new().format_finite(x).as_bytes());
    } else {
        out.extend_from_slice(x.to_string().as_bytes());
    }
}

/// Appends `n` in decimal.
pub fn push_u64(out: &mut Vec<u8>, n: u64) {
    out.extend_from_slice(itoa::Buffer::new().format(n).as_bytes());
}

/// `x` in shortest round-trip form.
pub fn f64_str(x: f64) -> String {
    let mut v = Vec::with_capacity(24);
    push_f64(&mut v, x);
    String::from_utf8_lossy(&v).into_owned()
}

/// Appends `x` as a JSON number (`null` when not finite: JSON has no NaN or infinity).
pub fn push_json_f64(out: &mut Vec<u8>, x: f64) {
    if x.is_finite() {
        push_f64(out, x);
    } else {
        out.extend_from_slice(b"null");
    }
}

/// Appends a CSV field, quoted (RFC 4180) when it holds a comma, a quote or a line break.
pub fn push_csv_text(out: &mut Vec<u8>, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        out.push(b'"');
        out.extend_from_slice(s.replace('"', "\"\"").as_bytes());
        out.push(b'"');
    } else {
        out.extend_from_slice(s.as_bytes());
    }
}

/// Appends a JSON string literal.
pub fn push_json_text(out: &mut Vec<u8>, s: &str) {
    // Serialising a &str into a Vec cannot fail.
    let _ = serde_json::to_writer(&mut *out, s);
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
            assert!(!s.contains("0.000000") && !s.contains("000000000."), "{s}");
        }
    }

    #[test]
    fn csv_and_json_text_are_escaped() {
        let mut s = Vec::new();
        push_csv_text(&mut s, "a, \"b\"");
        assert_eq!(s, b"\"a, \"\"b\"\"\"");
        let mut j = Vec::new();
        push_json_text(&mut j, "x\"y\\\n\u{1}");
        assert_eq!(j, b"\"x\\\"y\\\\\\n\\u0001\"");
        let mut n = Vec::new();
        push_json_f64(&mut n, f64::NAN);
        assert_eq!(n, b"null");
        assert_eq!(f64_str(f64::NEG_INFINITY), "-inf");
    }
}
