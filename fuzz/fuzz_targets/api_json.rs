//! The JSON bodies of the `softarm serve` API: `Robots::new("stiff-flop-2016")`, then the first
//! byte of the input picks `describe` (`POST /api/robot`), `forward`, `inverse` or `section`
//! and the rest is the request body (a robot given as TOML text inside it is fuzzed too).
//!
//! Properties: no panic; an error is a bounded message; an answer is JSON with no NaN or
//! infinity (serde_json writes them as `null`: no `null` outside the fields documented as
//! nullable); an inverse answer marked `all_feasible` has its pressures within the limits.
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::{fuzz_target, Corpus};
use softarm_cli::serve::api::Robots;
use softarm_fuzz::{assert_bounded_error, assert_json_finite};

/// Keys whose value may be `null` by design (docs/api.md): a section without a central passage,
/// grid nodes where Rivlin's map is undefined, densities outside the section (and their range
/// when no grid cell lies inside), and the shape
/// of a pose that cannot be drawn (then `shape_error` says why).
const NULLABLE: &[&str] = &[
    "passage",
    "nodes_mm",
    "density_kpa",
    "density_range_kpa",
    "shape",
];

fn robots() -> &'static Robots {
    static ROBOTS: OnceLock<Robots> = OnceLock::new();
    ROBOTS.get_or_init(|| Robots::new("stiff-flop-2016").expect("built-in robot"))
}

fuzz_target!(|data: &[u8]| -> Corpus {
    let Some((&which, body)) = data.split_first() else {
        return Corpus::Reject;
    };
    let Ok(body) = std::str::from_utf8(body) else {
        return Corpus::Reject;
    };
    let robots = robots();
    let (name, answer) = match which % 4 {
        0 => ("describe", robots.describe(body)),
        1 => ("forward", robots.forward(body)),
        2 => ("inverse", robots.inverse(body)),
        _ => ("section", robots.section(body)),
    };
    match answer {
        Ok(text) => {
            let v = assert_json_finite(name, &text, NULLABLE);
            if name == "inverse" && v["all_feasible"] == serde_json::Value::Bool(true) {
                let pressures = v["pressures_kpa"].as_array().expect("pressures_kpa");
                for (m, p) in pressures.iter().enumerate() {
                    for x in p.as_array().expect("a triple") {
                        let x = x.as_f64().expect("a number");
                        assert!(x >= 0.0, "inverse: module {} feasible with {x} kPa", m + 1);
                    }
                }
            }
        }
        Err(message) => assert_bounded_error(name, "", &message),
    }
    Corpus::Keep
});
