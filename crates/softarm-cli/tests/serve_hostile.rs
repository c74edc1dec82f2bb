//! `softarm serve` under hostile clients, through the real binary on 127.0.0.1: an absurd
//! Content-Length, slow-loris connections, robots beyond the request-size limits and many
//! concurrent requests. Every loop is bounded in count and time; every client socket has a read
//! timeout, so a server that stops answering fails the test instead of hanging it. The tests run
//! one at a time (they time answers; one test's load must not slow another's server).

mod common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use common::{arm, connect, floats, parse_answer, post, post_from_threads, Server};
use serde_json::{json, Value};
use softarm::loads::Loads;
use softarm::statics::ForwardOptions;

/// Held by each test for its whole run.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn one_at_a_time() -> MutexGuard<'static, ()> {
    // A failed test poisons the lock; the next test may run all the same.
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// The tracked tip of module 2 of stiff-flop-2016 under `pressures_kpa` [mm], by the library.
fn library_tip(pressures_kpa: &[[f64; 3]; 2]) -> Vec<f64> {
    let arm = arm("stiff-flop-2016");
    let pa: Vec<[f64; 3]> = pressures_kpa.iter().map(|p| p.map(|v| v * 1e3)).collect();
    let sol = arm
        .forward_statics(&pa, &Loads::none(), &ForwardOptions::default())
        .unwrap();
    assert!(sol.converged);
    sol.tracked_world_m[1].iter().map(|v| v * 1e3).collect()
}

/// A TOML description of `modules` modules, each with the three-chamber layout and `extra`
/// explicit chambers.
fn long_robot(modules: usize, extra: usize) -> String {
    let mut t = String::from("name = \"long\"\n");
    for _ in 0..modules {
        t.push_str(
            "[[module]]\nlength_mm = 20.0\nouter_radius_mm = 14.1\npassage_radius_mm = 2.5\n\
             youngs_modulus_kpa = 17.3\nweight_n = 0.1\n",
        );
        for j in 0..extra {
            t.push_str(&format!(
                "[[module.chamber]]\nangle_deg = {}\naxis_radius_mm = 10.0\ninner_radius_mm = 1.0\n\
                 outer_radius_mm = 1.5\nbraid_angle_deg = 89.0\nchannel = {}\n",
                60.0 + 360.0 * j as f64 / extra as f64,
                j % 3 + 1
            ));
        }
        t.push_str(
            "[module.chamber_triad]\nfirst_angle_deg = 0.0\naxis_radius_mm = 7.0\n\
             inner_radius_mm = 2.0\nouter_radius_mm = 3.0\nbraid_angle_deg = 89.0\n",
        );
    }
    t
}

/// How a slow-loris client ended: the server's status (0 = closed without an answer) and when.
struct Cut {
    status: u16,
    after: Duration,
}

/// A client that sends a request one byte every `pause`: its head (`in_head`) or its body. At most
/// 60 bytes; stops when the server answers or closes the connection.
fn slow_loris(addr: &str, in_head: bool, pause: Duration) -> Cut {
    let mut s = connect(addr);
    s.set_read_timeout(Some(pause)).unwrap();
    let start = Instant::now();
    let head = format!(
        "POST /api/forward HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: 1000\r\n\r\n"
    );
    let trickled: Vec<u8> = if in_head {
        head.into_bytes()
    } else {
        s.write_all(head.as_bytes()).unwrap();
        vec![b' '; 1000]
    };
    let mut raw = Vec::new();
    for byte in trickled.iter().take(60) {
        if s.write_all(std::slice::from_ref(byte)).is_err() {
            break;
        }
        let mut buf = [0u8; 4096];
        match s.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                raw.extend_from_slice(&buf[..n]);
                break;
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => continue,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
            Err(_) => break,
        }
    }
    // What is left of an answer (bounded by the read timeout).
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let _ = s.read_to_end(&mut raw);
    let status = if raw.is_empty() {
        0
    } else {
        parse_answer(&raw).0
    };
    Cut {
        status,
        after: start.elapsed(),
    }
}

/// After a request announcing a 93 GB body, 8 slow-loris connections and 4 requests carrying a
/// 1,000-module robot, all at once, a normal `/api/forward` is answered within 1 s with the
/// library's numbers; the slow clients are cut off (408 or closed) within the request timeout;
/// the server runs on.
#[test]
fn absurd_length_slow_loris_and_hostile_robots_leave_forward_answered_within_a_second() {
    let _serial = one_at_a_time();
    let mut server = Server::start(&[]);
    let addr = server.addr.clone();

    // The absurd Content-Length: 413 at once, without the body being read or allocated.
    let mut s = connect(&addr);
    s.write_all(
        format!(
            "POST /api/forward HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: 99999999999\r\n\r\n{{\"pressures_kpa\": "
        )
        .as_bytes(),
    )
    .unwrap();
    let mut raw = Vec::new();
    let _ = s.read_to_end(&mut raw);
    let (status, body) = parse_answer(&raw);
    assert_eq!(status, 413, "{body}");
    let v: Value = serde_json::from_str(&body).unwrap();
    assert!(v["error"].as_str().unwrap().contains("1048576"), "{v}");
    drop(s);
    std::thread::sleep(Duration::from_millis(200));
    server.assert_running();

    let pressures = [[10.0, 0.0, 2.0], [0.0, 30.0, 5.0]];
    let want = library_tip(&pressures);
    let hostile =
        json!({"robot": long_robot(1000, 0), "pressures_kpa": vec![[1.0, 0.0, 0.0]; 1000]});
    assert!(hostile.to_string().len() > 200_000);

    std::thread::scope(|scope| {
        let lorises: Vec<_> = (0..8)
            .map(|i| {
                let addr = addr.clone();
                scope.spawn(move || slow_loris(&addr, i % 2 == 0, Duration::from_millis(500)))
            })
            .collect();
        let hostiles: Vec<_> = (0..4)
            .map(|_| {
                let (addr, hostile) = (addr.clone(), hostile.clone());
                scope.spawn(move || post(&addr, "/api/forward", &hostile))
            })
            .collect();
        // Let the slow clients connect and the hostile requests arrive.
        std::thread::sleep(Duration::from_millis(300));
        let start = Instant::now();
        let (status, got) = post(
            &addr,
            "/api/forward",
            &json!({"robot": "stiff-flop-2016", "pressures_kpa": pressures}),
        );
        let took = start.elapsed();
        assert_eq!(status, 200, "{got}");
        assert_eq!(floats(&got["tips_mm"][1]), want);
        assert!(
            took < Duration::from_secs(1),
            "forward answered in {took:?} under attack"
        );

        for h in hostiles {
            let (status, v) = h.join().unwrap();
            assert_eq!(status, 400, "{v}");
            let message = v["error"].as_str().unwrap();
            assert!(
                message.contains("1000 modules") && message.contains("at most 64"),
                "{message}"
            );
        }
        for (i, l) in lorises.into_iter().enumerate() {
            let cut = l.join().unwrap();
            // A slow head: the connection is closed by the 5 s header timeout. A slow body: 408
            // at the 10 s request timeout.
            let (status, deadline) = if i % 2 == 0 { (0, 5) } else { (408, 10) };
            assert_eq!(cut.status, status, "slow client {i} after {:?}", cut.after);
            let deadline = Duration::from_secs(deadline);
            // The server's timer starts when it accepts the connection, which can be a little
            // before this client's clock starts (after `connect` returns): a cut-off up to
            // 250 ms early on this clock is the deadline on the server's.
            assert!(
                cut.after + Duration::from_millis(250) >= deadline
                    && cut.after < deadline + Duration::from_secs(3),
                "slow client {i} cut off after {:?}, expected {deadline:?}",
                cut.after
            );
        }
    });
    server.assert_running();
    let (status, got) = post(
        &addr,
        "/api/forward",
        &json!({"robot": "stiff-flop-2016", "pressures_kpa": pressures}),
    );
    assert_eq!(status, 200, "{got}");
    assert_eq!(floats(&got["tips_mm"][1]), want);
}

/// 500 forward requests from 16 threads at once, each with its own pressures: every one answered
/// 200 with the library's tip bit for bit.
#[test]
fn five_hundred_concurrent_requests_all_answered_correctly() {
    let _serial = one_at_a_time();
    let mut server = Server::start(&[]);
    let pressures = |k: usize| {
        [
            [(k % 20) as f64, 0.0, 1.0],
            [0.0, (k / 20) as f64 * 2.0, 0.0],
        ]
    };
    let results = post_from_threads(
        &server.addr,
        "/api/forward",
        16,
        500,
        |k| json!({"pressures_kpa": pressures(k), "samples": 2, "rings": 0}),
    );
    assert_eq!(results.len(), 500);
    for (k, status, v) in results {
        assert_eq!(status, 200, "request {k}: {v}");
        assert_eq!(
            floats(&v["tips_mm"][1]),
            library_tip(&pressures(k)),
            "request {k}"
        );
    }
    server.assert_running();
}

/// Robots beyond the request-size limits get 400 naming the limit; a robot at the limits (64
/// modules, 12 chambers each) is accepted; a drawing beyond the point budget gets 400.
#[test]
fn request_size_limits_give_400_with_the_limit() {
    let _serial = one_at_a_time();
    let server = Server::start(&[]);
    let addr = &server.addr;
    let cases = [
        (long_robot(65, 0), 65, "65 modules"),
        (long_robot(2, 10), 2, "13 chambers"),
    ];
    for (robot, modules, words) in cases {
        let (status, v) = post(
            addr,
            "/api/forward",
            &json!({"robot": robot, "pressures_kpa": vec![[0.0; 3]; modules]}),
        );
        assert_eq!(status, 400, "{v}");
        let message = v["error"].as_str().unwrap();
        assert!(message.contains(words), "{message}");
        for path in ["/api/robot", "/api/section"] {
            let (status, v) = post(
                addr,
                path,
                &json!({"robot": robot, "module": 1, "kappa_per_m": 1.0, "phi_deg": 0.0, "length_mm": 20.0}),
            );
            assert_eq!(status, 400, "{path}: {v}");
        }
    }
    let mut tip_bodies = long_robot(1, 0);
    for _ in 0..17 {
        tip_bodies.push_str("[[module.tip_body]]\nmass_g = 1.0\noffset_mm = [0.0, 0.0, 0.0]\n");
    }
    let (status, v) = post(addr, "/api/robot", &json!({ "robot": tip_bodies }));
    assert_eq!(status, 400, "{v}");
    assert!(
        v["error"].as_str().unwrap().contains("17 tip bodies"),
        "{v}"
    );

    // At the limits: 64 modules of 12 chambers (3 + 9) are accepted and described.
    let (status, v) = post(addr, "/api/robot", &json!({ "robot": long_robot(64, 9) }));
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["modules"].as_array().unwrap().len(), 64);
    assert_eq!(v["modules"][63]["chambers"].as_array().unwrap().len(), 12);

    // 64 modules × (4 × 501 + 50 × 40) points is over the budget of 100,000; the default drawing
    // (4 × 25 + 5 × 40 per module) is within it.
    let long = long_robot(64, 0);
    let (status, v) = post(
        addr,
        "/api/forward",
        &json!({"robot": long, "pressures_kpa": vec![[0.0; 3]; 64], "samples": 500, "rings": 50}),
    );
    assert_eq!(status, 400, "{v}");
    let message = v["error"].as_str().unwrap();
    assert!(
        message.contains("256256 points") && message.contains("at most 100000"),
        "{message}"
    );
    let (status, v) = post(
        addr,
        "/api/forward",
        &json!({"robot": long, "pressures_kpa": vec![[0.0; 3]; 64], "gravity": false}),
    );
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["converged"], json!(true), "{v}");
    assert_eq!(v["shape"].as_array().unwrap().len(), 64);
}

/// A chunked body (no Content-Length) is cut at 1 MiB: 413 with the JSON error, and the server
/// answers the next request.
#[test]
fn a_chunked_body_over_the_limit_gets_413() {
    let _serial = one_at_a_time();
    let mut server = Server::start(&[]);
    let addr = server.addr.clone();
    let mut s = connect(&addr);
    s.write_all(
        format!("POST /api/forward HTTP/1.1\r\nHost: {addr}\r\nTransfer-Encoding: chunked\r\n\r\n")
            .as_bytes(),
    )
    .unwrap();
    let chunk = vec![b' '; 64 * 1024];
    // 2 MiB in 32 chunks; the server may answer and close before all are sent.
    for _ in 0..32 {
        let mut piece = format!("{:x}\r\n", chunk.len()).into_bytes();
        piece.extend_from_slice(&chunk);
        piece.extend_from_slice(b"\r\n");
        if s.write_all(&piece).is_err() {
            break;
        }
    }
    let _ = s.write_all(b"0\r\n\r\n");
    let mut raw = Vec::new();
    let _ = s.read_to_end(&mut raw);
    let (status, body) = parse_answer(&raw);
    assert_eq!(status, 413, "{body}");
    let v: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(v["error"], json!("request body over 1048576 bytes"));
    server.assert_running();
    let (status, v) = post(
        &addr,
        "/api/forward",
        &json!({"pressures_kpa": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]}),
    );
    assert_eq!(status, 200, "{v}");
}

/// With the 256 requests in progress that the server takes at once (bodies still arriving), more
/// get 503 at once instead of waiting; once the clients are gone the server answers normally.
#[test]
fn requests_beyond_the_in_flight_limit_get_503_at_once() {
    let _serial = one_at_a_time();
    let mut server = Server::start(&[]);
    let addr = server.addr.clone();
    let head = format!(
        "POST /api/forward HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{{"
    );
    // 300, not 256: a probe below may be in progress when the last of these arrive, and take
    // one of the 256 places.
    let pending: Vec<TcpStream> = (0..300)
        .map(|_| {
            let mut s = connect(&addr);
            s.write_all(head.as_bytes()).unwrap();
            s
        })
        .collect();
    let normal = json!({"pressures_kpa": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]});
    // Until the server has taken up the waiting requests a probe may still be answered 200;
    // then it must be refused with 503 promptly.
    let start = Instant::now();
    let (refused, took) = loop {
        assert!(
            start.elapsed() < Duration::from_secs(4),
            "no 503 with 300 requests waiting for their bodies"
        );
        let asked = Instant::now();
        let (status, v) = post(&addr, "/api/forward", &normal);
        if status == 503 {
            break (v, asked.elapsed());
        }
        assert_eq!(status, 200, "{v}");
        std::thread::sleep(Duration::from_millis(50));
    };
    let message = refused["error"].as_str().unwrap();
    assert!(message.contains("too many requests"), "{message}");
    assert!(took < Duration::from_secs(1), "503 after {took:?}");
    drop(pending);
    server.assert_running();
    let start = Instant::now();
    loop {
        let (status, v) = post(&addr, "/api/forward", &normal);
        if status == 200 {
            break;
        }
        assert_eq!(status, 503, "{v}");
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "still refusing after the clients left"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}
