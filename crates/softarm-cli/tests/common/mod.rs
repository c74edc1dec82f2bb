//! Helpers shared by the CLI's integration tests: running the binary, temporary directories and
//! files, reading its CSV and JSON outputs, the example and shared data files, and a minimal HTTP
//! client for `softarm serve`.
//!
//! Each test file is its own crate and uses only some of these helpers, so the rest would be
//! reported as dead code in that crate.
#![allow(dead_code)]

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use serde_json::Value;
use softarm::statics::Arm;
use softarm::Robot;

// ------------------------------------------------------------------------------- files and data

/// The real no-load tracker log (TMTDyn, github.com/smhadisadati/TMTDyn).
pub const LOG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/stiff-flop-noload.csv"
);

/// The committed example data set imported from [`LOG`].
pub const DATASET: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../examples/stiff-flop-noload-dataset.csv"
);

/// The steady-state times (s) of [`LOG`] the example data set was imported at.
pub const AT: &str = "8.7,15.15,21.7,26.2,31.1,35.1,39.2,44.6,50.9";

/// The repository's root directory.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The path of `examples/<name>` in the repository.
pub fn examples(name: &str) -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/").to_string() + name
}

/// The arm of a built-in robot name or a description file.
pub fn arm(robot: &str) -> Arm {
    Arm::from_description(Robot::load(robot).unwrap()).unwrap()
}

// ------------------------------------------------------------------------------- the binary

/// Runs `softarm args` with stdin empty and waits for it.
pub fn softarm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_softarm"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("running softarm")
}

/// Runs `softarm args` in the directory `dir` with stdin empty and waits for it.
pub fn softarm_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_softarm"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .expect("running softarm")
}

/// Runs softarm with stdout on the given sink and stdin empty; kills it after `limit` (then panics).
pub fn softarm_to(args: &[&str], stdout: Stdio, limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_softarm"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(Stdio::piped())
        .spawn()
        .expect("running softarm");
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("softarm {args:?} ran longer than {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The arguments of `softarm actuator` for chamber 1 of module 1 of `robot` over `stretch`
/// (`from:to:step`).
pub fn actuator_args<'a>(robot: &'a str, stretch: &'a str) -> Vec<&'a str> {
    vec![
        "actuator",
        "--robot",
        robot,
        "--module",
        "1",
        "--chamber",
        "1",
        "--stretch",
        stretch,
    ]
}

/// The standard output of a run as text (invalid UTF-8 replaced).
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The standard error of a run as text (invalid UTF-8 replaced).
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The run exited with status `code` and its stderr holds `message` (stderr shown on failure).
pub fn assert_fails(o: &Output, code: i32, message: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{err}");
    assert!(err.contains(message), "{message:?} not in: {err}");
}

/// The run did not panic: no panic message and not Rust's panic exit status 101.
pub fn assert_no_panic(o: &Output, what: &str) {
    let err = stderr(o);
    assert!(!err.contains("panicked"), "{what}: {err}");
    assert_ne!(o.status.code(), Some(101), "{what}: {err}");
}

// ------------------------------------------------------------------------------- temporary files

/// A fresh directory under the system temp dir, unique per test and process; removed on drop.
pub struct TempDir(PathBuf);

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for TempDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A new [`TempDir`] whose name holds `tag` (for finding it while a test runs).
pub fn temp_dir(tag: &str) -> TempDir {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let dir = std::env::temp_dir().join(format!(
        "softarm-cli-test-{tag}-{}-{n}-{nanos}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    TempDir(dir)
}

/// Writes `text` to `dir/name`; returns the path as a string (for the command line).
pub fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// A path as a string (for the command line).
pub fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

// ------------------------------------------------------------------------------- outputs

/// Rows of a CSV text as maps column → cell.
pub fn csv_records(text: &str) -> Vec<HashMap<String, String>> {
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let headers = rdr.headers().unwrap().clone();
    rdr.records()
        .map(|r| {
            let r = r.unwrap();
            headers
                .iter()
                .zip(r.iter())
                .map(|(h, c)| (h.to_string(), c.to_string()))
                .collect()
        })
        .collect()
}

/// A CSV text as its header and its rows of cells.
pub fn csv_table(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let headers = rdr.headers().unwrap().iter().map(String::from).collect();
    let rows = rdr
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    (headers, rows)
}

/// Every number of a JSON value, nested arrays flattened in order (panics on anything else).
pub fn floats(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(floats).collect(),
        Value::Number(n) => vec![n.as_f64().unwrap()],
        other => panic!("not a number array: {other}"),
    }
}

// ------------------------------------------------------------------------------- softarm serve

/// A running `softarm serve` on an ephemeral loopback port, killed on drop.
pub struct Server {
    child: Child,
    /// `127.0.0.1:port`, as printed on its stdout.
    pub addr: String,
}

impl Server {
    /// Starts `softarm serve --port 0 args` and reads the address it prints.
    pub fn start(args: &[&str]) -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_softarm"))
            .args(["serve", "--port", "0"])
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("starting softarm serve");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let start = line.find("http://").expect("the URL on stdout") + "http://".len();
        let addr = line[start..].split('/').next().unwrap().to_string();
        assert!(addr.starts_with("127.0.0.1:"), "binds loopback: {line}");
        Server { child, addr }
    }

    /// The process has not exited.
    pub fn assert_running(&mut self) {
        assert!(
            self.child.try_wait().unwrap().is_none(),
            "softarm serve exited"
        );
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A connection to `addr` with read and write timeouts of a minute (a silent server fails the test).
pub fn connect(addr: &str) -> TcpStream {
    let s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    s.set_write_timeout(Some(Duration::from_secs(60))).unwrap();
    s
}

/// The status and body of a raw HTTP answer.
pub fn parse_answer(raw: &[u8]) -> (u16, String) {
    let text = String::from_utf8_lossy(raw).into_owned();
    let status: u16 = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or_else(|| panic!("no status line in {text:?}"));
    let body = text
        .split_once("\r\n\r\n")
        .map_or(String::new(), |(_, b)| b.to_string());
    (status, body)
}

/// One request on a fresh connection: (status, body).
pub fn request(addr: &str, method: &str, path: &str, body: &[u8]) -> (u16, String) {
    let mut s = connect(addr);
    let head = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    s.write_all(head.as_bytes()).unwrap();
    // The server may answer (413) and stop reading before the whole body is sent.
    let _ = s.write_all(body);
    let mut raw = Vec::new();
    let _ = s.read_to_end(&mut raw);
    parse_answer(&raw)
}

/// One POST of a JSON body on a fresh connection: (status, JSON body).
pub fn post(addr: &str, path: &str, body: &Value) -> (u16, Value) {
    let (status, text) = request(addr, "POST", path, body.to_string().as_bytes());
    let v = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{e}: {}", &text[..text.len().min(400)]));
    (status, v)
}

/// POSTs `body(k)` to `path` for every k in 0..requests from `threads` threads at once (thread t
/// sends k = t, t + threads, …): (k, status, JSON answer) of each request.
pub fn post_from_threads(
    addr: &str,
    path: &str,
    threads: usize,
    requests: usize,
    body: impl Fn(usize) -> Value + Sync,
) -> Vec<(usize, u16, Value)> {
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let body = &body;
                scope.spawn(move || {
                    (t..requests)
                        .step_by(threads)
                        .map(|k| {
                            let (status, v) = post(addr, path, &body(k));
                            (k, status, v)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    })
}
