//! What every softarm fuzz target shares: an allocator that enforces a per-allocation limit,
//! and the checks of the properties softarm promises for any input (finite numbers out, error
//! messages of bounded length).
//!
//! # The allocation limit
//! libFuzzer's `-malloc_limit_mb` only works through a sanitizer's allocator hooks, which a
//! stable-Rust build does not have. [`LimitedAlloc`] (the global allocator of every target)
//! does the same job: a single allocation larger than `SOFTARM_FUZZ_MALLOC_LIMIT_MB` mebibytes
//! (environment, read once; default [`DEFAULT_MALLOC_LIMIT_MB`]) prints a message and aborts,
//! which libFuzzer reports as a crash and saves the input. `-rss_limit_mb` (libFuzzer's own
//! watchdog thread) bounds the total.

// The allocator is the one place that needs unsafe: `GlobalAlloc` is an unsafe trait whose
// methods forward raw pointers to the system allocator unchanged.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Largest single allocation, mebibytes, when `SOFTARM_FUZZ_MALLOC_LIMIT_MB` is not set.
pub const DEFAULT_MALLOC_LIMIT_MB: usize = 1024;

/// Longest error message a reader may produce, in characters, not counting the origin (file
/// name) it starts with: messages quote a short excerpt of a bad cell or line, never the whole
/// of it. The CLI quotes up to 200 characters of a header, escaped (a control character is
/// written as `\u{4}`, up to 10 characters each): 2,500 leaves room for that and the fixed text,
/// and still catches a whole echo of a long cell. `SOFTARM_FUZZ_MAX_ERROR_CHARS` overrides it
/// (to look past a known defect of this kind while it is being fixed).
pub const MAX_ERROR_CHARS: usize = 2500;

fn max_error_chars() -> usize {
    static LIMIT: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *LIMIT.get_or_init(|| {
        std::env::var("SOFTARM_FUZZ_MAX_ERROR_CHARS")
            .ok()
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or(MAX_ERROR_CHARS)
    })
}

/// The system allocator with a limit on the size of one allocation (see the module docs).
pub struct LimitedAlloc;

/// The limit in bytes; 0 = not read yet.
static LIMIT_BYTES: AtomicUsize = AtomicUsize::new(0);

fn limit_bytes() -> usize {
    let limit = LIMIT_BYTES.load(Ordering::Relaxed);
    if limit != 0 {
        return limit;
    }
    // Reading the environment allocates: mark the limit as "unlimited" while it is read so the
    // nested allocations do not recurse, then store the real one.
    LIMIT_BYTES.store(usize::MAX, Ordering::Relaxed);
    let mb = std::env::var("SOFTARM_FUZZ_MALLOC_LIMIT_MB")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&mb| mb > 0)
        .unwrap_or(DEFAULT_MALLOC_LIMIT_MB);
    let limit = mb.saturating_mul(1 << 20);
    LIMIT_BYTES.store(limit, Ordering::Relaxed);
    limit
}

#[cold]
fn over_limit(size: usize) -> ! {
    // No allocation here: a fixed message and the size written digit by digit.
    let mut digits = [0u8; 20];
    let mut i = digits.len();
    let mut v = size;
    loop {
        i -= 1;
        digits[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(b"==softarm-fuzz== out-of-memory (malloc(");
    let _ = err.write_all(&digits[i..]);
    let _ = err.write_all(b")): one allocation over SOFTARM_FUZZ_MALLOC_LIMIT_MB\n");
    std::process::abort()
}

unsafe impl GlobalAlloc for LimitedAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > limit_bytes() {
            over_limit(layout.size());
        }
        System.alloc(layout)
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > limit_bytes() {
            over_limit(layout.size());
        }
        System.alloc_zeroed(layout)
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > limit_bytes() {
            over_limit(new_size);
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static ALLOCATOR: LimitedAlloc = LimitedAlloc;

/// Asserts that an error message is non-empty and at most [`MAX_ERROR_CHARS`] characters after
/// the `origin` it may start with.
pub fn assert_bounded_error(what: &str, origin: &str, message: &str) {
    assert!(!message.trim().is_empty(), "{what}: empty error message");
    let body = message.strip_prefix(origin).unwrap_or(message);
    let chars = body.chars().count();
    let limit = max_error_chars();
    assert!(
        chars <= limit,
        "{what}: error message of {chars} characters (limit {limit}): {}…",
        body.chars().take(200).collect::<String>()
    );
}

/// Asserts that every number is finite, naming the quantity.
pub fn assert_finite(what: &str, values: &[f64]) {
    for (i, v) in values.iter().enumerate() {
        assert!(v.is_finite(), "{what}[{i}] = {v} is not finite");
    }
}

/// Asserts that a JSON answer of the API holds no NaN or infinity. serde_json writes a
/// non-finite f64 as `null`, so a `null` anywhere is a finding, except under the object keys
/// `nullable` names, whose values may be null by design (e.g. a density outside the section).
pub fn assert_json_finite(what: &str, text: &str, nullable: &[&str]) -> serde_json::Value {
    let value: serde_json::Value = serde_json::from_str(text)
        .unwrap_or_else(|e| panic!("{what}: the answer is not JSON ({e}): {text:.200}"));
    walk_json(what, "$", &value, nullable);
    value
}

fn walk_json(what: &str, path: &str, v: &serde_json::Value, nullable: &[&str]) {
    use serde_json::Value;
    match v {
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                walk_json(what, &format!("{path}[{i}]"), item, nullable);
            }
        }
        Value::Object(map) => {
            for (k, item) in map {
                if !nullable.contains(&k.as_str()) {
                    walk_json(what, &format!("{path}.{k}"), item, nullable);
                }
            }
        }
        Value::Number(n) => {
            if let Some(f) = n.as_f64() {
                assert!(f.is_finite(), "{what}: {path} = {f} is not finite");
            }
        }
        Value::Null => panic!("{what}: {path} is null (a NaN or infinity written by serde_json)"),
        Value::String(_) | Value::Bool(_) => {}
    }
}

/// Asserts that two data sets are the same up to the rounding of the unit conversions of their
/// CSV form (m ↔ mm, Pa ↔ kPa, N·m ↔ N·mm: a value written in file units and read back may
/// differ from the original in its last bits, at most a few ulp): ids, splits and module counts
/// exactly, numbers within 4 ε relative.
pub fn assert_same_dataset(what: &str, a: &softarm::DataSet, b: &softarm::DataSet) {
    let close =
        |x: f64, y: f64| x == y || (x - y).abs() <= 4.0 * f64::EPSILON * x.abs().max(y.abs());
    assert_eq!(a.rows.len(), b.rows.len(), "{what}: trial count");
    for (ta, tb) in a.rows.iter().zip(&b.rows) {
        assert_eq!(ta.id, tb.id, "{what}: trial id");
        assert_eq!(ta.split, tb.split, "{what}: trial {:?} split", ta.id);
        assert_eq!(
            ta.modules.len(),
            tb.modules.len(),
            "{what}: trial {:?}",
            ta.id
        );
        for (m, (ra, rb)) in ta.modules.iter().zip(&tb.modules).enumerate() {
            let mut xa: Vec<f64> = ra
                .position_world_m
                .iter()
                .chain(&ra.pressures_pa)
                .copied()
                .collect();
            let mut xb: Vec<f64> = rb
                .position_world_m
                .iter()
                .chain(&rb.pressures_pa)
                .copied()
                .collect();
            assert_eq!(
                ra.load.is_some(),
                rb.load.is_some(),
                "{what}: trial {:?} load",
                ta.id
            );
            for (load, out) in [(&ra.load, &mut xa), (&rb.load, &mut xb)] {
                if let Some(l) = load {
                    out.extend(l.force_world_n.iter().chain(&l.moment_world_nm));
                    out.extend(l.point_tip_m.iter().flatten());
                }
            }
            for (x, y) in xa.iter().zip(&xb) {
                assert!(
                    close(*x, *y),
                    "{what}: trial {:?} module {}: {x} became {y} ({xa:?} → {xb:?})",
                    ta.id,
                    m + 1
                );
            }
        }
    }
}

/// Writes `data` to this process's scratch file (for readers that take a path) and returns the
/// path. The file lives in `/dev/shm` where it exists (memory), else the temporary directory.
pub fn scratch_file(name: &str, data: &[u8]) -> String {
    let dir = if std::path::Path::new("/dev/shm").is_dir() {
        std::path::PathBuf::from("/dev/shm")
    } else {
        std::env::temp_dir()
    };
    let path = dir.join(format!("softarm-fuzz-{}-{name}", std::process::id()));
    std::fs::write(&path, data).expect("writing the scratch file");
    path.to_string_lossy().into_owned()
}
