//! The tidy data set (`softarm::dataset`): `DataSet::from_csv_reader` on the raw bytes, its
//! check against the built-in robots, its CSV form read back, and inverse statics of its first
//! trials on the robot it fits.
//!
//! Properties: no panic; an error message is bounded; an accepted data set has trials with
//! non-empty ids, the same module count throughout and finite SI values; writing it and reading
//! it back gives the same data set exactly (shortest round-trip numbers); inverse statics at its
//! measured positions is finite where it succeeds.
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use softarm::statics::Arm;
use softarm::DataSet;
use softarm_fuzz::{assert_bounded_error, assert_finite, assert_same_dataset};

const ORIGIN: &str = "fuzz-data.csv";

/// Trials of an accepted data set that go through inverse statics.
const INVERSE_TRIALS: usize = 3;

fn arms() -> &'static [Arm] {
    static ARMS: OnceLock<Vec<Arm>> = OnceLock::new();
    ARMS.get_or_init(|| {
        ["stiff-flop-module", "stiff-flop-2016"]
            .iter()
            .map(|name| softarm_cli::robot_cmd::load_arm(name).expect("built-in robot"))
            .collect()
    })
}

fuzz_target!(|data: &[u8]| {
    let ds = match DataSet::from_csv_reader(data, ORIGIN) {
        Ok(ds) => ds,
        Err(e) => {
            assert_bounded_error("DataSet::from_csv_reader", ORIGIN, &e.to_string());
            return;
        }
    };
    assert!(!ds.is_empty(), "an empty data set was accepted");
    let modules = ds.module_count();
    for trial in &ds.rows {
        assert!(
            !trial.id.is_empty(),
            "a trial with an empty id was accepted"
        );
        assert_eq!(
            trial.modules.len(),
            modules,
            "trial {:?}: module count",
            trial.id
        );
        for (m, r) in trial.modules.iter().enumerate() {
            let what = format!("trial {:?} module {}", trial.id, m + 1);
            assert_finite(&format!("{what} position"), &r.position_world_m);
            assert_finite(&format!("{what} pressures"), &r.pressures_pa);
            if let Some(load) = &r.load {
                assert_finite(&format!("{what} force"), &load.force_world_n);
                assert_finite(&format!("{what} moment"), &load.moment_world_nm);
                if let Some(point) = &load.point_tip_m {
                    assert_finite(&format!("{what} load point"), point);
                }
            }
        }
    }

    let text = ds.to_csv_string();
    let back = DataSet::from_csv_str(&text, "round trip").unwrap_or_else(|e| {
        panic!("the CSV form of an accepted data set is refused: {e}\n{text:.2000}")
    });
    assert_same_dataset("CSV round trip", &ds, &back);

    for arm in arms() {
        match ds.check_against(arm.robot(), ORIGIN) {
            Ok(()) => {
                assert_eq!(modules, arm.module_count());
                for trial in ds.rows.iter().take(INVERSE_TRIALS) {
                    match arm.inverse_statics(&trial.positions_world_m(), &trial.loads(arm.robot()))
                    {
                        Ok(sol) => {
                            for (m, module) in sol.modules.iter().enumerate() {
                                let what = format!("trial {:?} module {}", trial.id, m + 1);
                                assert_finite(
                                    &format!("{what} inverse pressures"),
                                    &module.pressures_pa,
                                );
                                assert_finite(&format!("{what} inverse q"), &module.q);
                            }
                        }
                        Err(e) => assert_bounded_error("inverse_statics", "", &e.to_string()),
                    }
                }
            }
            Err(e) => assert_bounded_error("DataSet::check_against", ORIGIN, &e.to_string()),
        }
    }
});
