//! The STIFF-FLOP tracker log (`softarm::tracker`): `TrackerLog::from_csv_reader` on the raw
//! bytes, steady-state detection, and the import of the detected plateaus (or the middle of the
//! log) on both clocks into the tidy data set.
//!
//! Properties: no panic; an error message is bounded; an accepted log has finite samples; the
//! plateaus lie inside the log's time span in order; an import that succeeds gives a data set of
//! finite SI values and windows of at least one sample, which round-trips through its CSV form.
#![no_main]

use libfuzzer_sys::fuzz_target;
use softarm::tracker::{Clock, ImportOptions, SteadyOptions};
use softarm::{DataSet, TrackerLog};
use softarm_fuzz::{assert_bounded_error, assert_finite, assert_same_dataset};

const ORIGIN: &str = "fuzz-log.csv";

/// Plateaus imported at most (each is a window average over the log).
const MAX_INSTANTS: usize = 12;

fuzz_target!(|data: &[u8]| {
    let log = match TrackerLog::from_csv_reader(data, ORIGIN) {
        Ok(log) => log,
        Err(e) => {
            assert_bounded_error("TrackerLog::from_csv_reader", ORIGIN, &e.to_string());
            return;
        }
    };
    assert_eq!(log.samples.len(), log.lines.len());
    for (s, line) in log.samples.iter().zip(&log.lines) {
        let what = format!("line {line}");
        assert_finite(&format!("{what} time"), &[s.time_s]);
        assert_finite(&format!("{what} pressures"), &s.pressures_bar);
        assert_finite(&format!("{what} base"), &s.base_mm);
        assert_finite(&format!("{what} tip"), &s.tip_mm);
        assert_finite(&format!("{what} quaternion"), &s.tip_quaternion);
        if let Some(ft) = &s.force_torque {
            assert_finite(&format!("{what} force/torque"), ft);
        }
    }
    let (first, last) = match (log.samples.first(), log.samples.last()) {
        (Some(a), Some(b)) => (a.time_s, b.time_s),
        _ => return,
    };

    let mut instants = match log.detect_steady_states(&SteadyOptions::default()) {
        Ok(plateaus) => {
            let mut previous = f64::NEG_INFINITY;
            for p in &plateaus {
                assert_finite("plateau", &[p.start_s, p.end_s, p.instant_s]);
                assert!(p.start_s <= p.instant_s && p.instant_s <= p.end_s, "{p:?}");
                assert!(
                    p.start_s >= first && p.end_s <= last,
                    "{p:?} outside {first}..{last}"
                );
                assert!(p.start_s >= previous, "plateaus out of order: {p:?}");
                previous = p.start_s;
            }
            plateaus
                .iter()
                .map(|p| p.instant_s)
                .take(MAX_INSTANTS)
                .collect()
        }
        Err(e) => {
            assert_bounded_error("detect_steady_states", ORIGIN, &e.to_string());
            Vec::new()
        }
    };
    if instants.is_empty() {
        instants.push(0.5 * (first + last));
    }

    for clock in [Clock::Logged, Clock::RunningSum] {
        let options = ImportOptions {
            clock,
            ..ImportOptions::default()
        };
        match log.import(&instants, &options) {
            Ok(imported) => {
                assert_eq!(imported.windows.len(), imported.dataset.len());
                for w in &imported.windows {
                    assert!(w.samples >= 1, "an empty window was imported: {w:?}");
                }
                for trial in &imported.dataset.rows {
                    for r in &trial.modules {
                        let what = format!("{clock:?} trial {:?}", trial.id);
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
                let text = imported.dataset.to_csv_string();
                let back = DataSet::from_csv_str(&text, "round trip").unwrap_or_else(|e| {
                    panic!("the imported data set is refused when read back: {e}\n{text:.2000}")
                });
                assert_same_dataset("CSV round trip of the import", &imported.dataset, &back);
            }
            Err(e) => assert_bounded_error("TrackerLog::import", ORIGIN, &e.to_string()),
        }
    }
});
