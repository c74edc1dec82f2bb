//! `softarm serve`: a local browser viewer of the arm's statics. The page (HTML/JS/CSS embedded in
//! the binary, no network access needed) calls the JSON API of [`api`], documented in
//! `docs/api.md`; this module holds the HTTP side: binding, worker threads, routing, body limits.

pub mod api;

use std::io::Read;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Context;
use tiny_http::{Header, Method, Request, Response, Server, StatusCode};

pub use api::Robots;

/// Largest accepted request body \[bytes\]; larger bodies get 413.
pub const MAX_BODY_BYTES: usize = 1 << 20;

/// Options of `softarm serve`.
pub struct Options<'a> {
    /// Robot shown first: a built-in name or a TOML file.
    pub robot: &'a str,
    /// Interface address to bind (127.0.0.1 unless the user says otherwise).
    pub bind: &'a str,
    /// TCP port; 0 = any free port.
    pub port: u16,
}

/// The embedded page: (path, content type, body).
const ASSETS: &[(&str, &str, &str)] = &[
    (
        "/",
        "text/html; charset=utf-8",
        include_str!("assets/index.html"),
    ),
    (
        "/viewer.js",
        "text/javascript; charset=utf-8",
        include_str!("assets/viewer.js"),
    ),
    (
        "/viewer.css",
        "text/css; charset=utf-8",
        include_str!("assets/viewer.css"),
    ),
];

/// `softarm serve`: binds, prints the URL and answers requests until killed.
pub fn run(options: &Options) -> anyhow::Result<ExitCode> {
    let robots = Arc::new(Robots::new(options.robot)?);
    let listener = std::net::TcpListener::bind((options.bind, options.port))
        .with_context(|| format!("cannot listen on {}:{}", options.bind, options.port))?;
    // No Nagle: tiny_http writes a response's head and body separately, and on a kept-alive
    // connection the body would wait for the client's delayed ACK (40 ms on Linux). Accepted
    // sockets inherit the option from the listener.
    socket2::SockRef::from(&listener)
        .set_tcp_nodelay(true)
        .context("setting TCP_NODELAY")?;
    let server = Server::from_listener(listener, None)
        .map_err(|e| anyhow::anyhow!("cannot serve on {}:{}: {e}", options.bind, options.port))?;
    let addr = server
        .server_addr()
        .to_ip()
        .context("the server has no IP address")?;
    println!(
        "softarm viewer: http://{addr}/  (robot {}; Ctrl-C stops)",
        options.robot
    );
    use std::io::Write;
    std::io::stdout().flush().ok();

    let server = Arc::new(server);
    let workers = std::thread::available_parallelism().map_or(4, |n| n.get().max(4));
    let handles: Vec<_> = (0..workers)
        .map(|_| {
            let (server, robots) = (Arc::clone(&server), Arc::clone(&robots));
            std::thread::spawn(move || {
                while let Ok(request) = server.recv() {
                    handle(request, &robots);
                }
            })
        })
        .collect();
    for h in handles {
        let _ = h.join();
    }
    Ok(ExitCode::SUCCESS)
}

/// A `(status, content type, body)` answer.
type Answer = (u16, &'static str, Vec<u8>);

fn json_answer(status: u16, body: String) -> Answer {
    (status, "application/json", body.into_bytes())
}

/// Answers one request; a panic inside the computation becomes a 500, never a dead worker.
fn handle(mut request: Request, robots: &Robots) {
    let answer =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| route(&mut request, robots)))
            .unwrap_or_else(|_| json_answer(500, api::error_json("internal error")));
    let (status, content_type, body) = answer;
    let header = Header::from_bytes("Content-Type", content_type).expect("a valid header");
    let no_cache = Header::from_bytes("Cache-Control", "no-store").expect("a valid header");
    // Always Content-Length, never chunked: simpler for every client.
    let response = Response::from_data(body)
        .with_chunked_threshold(usize::MAX)
        .with_status_code(StatusCode(status))
        .with_header(header)
        .with_header(no_cache);
    // The client may have gone away (a superseded request): nothing to do about it.
    let _ = request.respond(response);
}

fn route(request: &mut Request, robots: &Robots) -> Answer {
    let url = request.url().split('?').next().unwrap_or("").to_string();
    match (request.method(), url.as_str()) {
        (Method::Get, "/api/robots") => json_answer(200, robots.list_json()),
        (Method::Post, path) if path.starts_with("/api/") => {
            let body = match read_body(request) {
                Ok(b) => b,
                Err(answer) => return answer,
            };
            let result = match path {
                "/api/robot" => robots.describe(&body),
                "/api/forward" => robots.forward(&body),
                "/api/inverse" => robots.inverse(&body),
                "/api/section" => robots.section(&body),
                _ => return json_answer(404, api::error_json("no such endpoint")),
            };
            match result {
                Ok(json) => json_answer(200, json),
                Err(message) => json_answer(400, api::error_json(&message)),
            }
        }
        (_, path) if path.starts_with("/api/") => {
            json_answer(405, api::error_json("use POST (GET only for /api/robots)"))
        }
        (Method::Get | Method::Head, path) => match ASSETS.iter().find(|(p, _, _)| *p == path) {
            Some((_, content_type, body)) => (200, content_type, body.as_bytes().to_vec()),
            None => (404, "text/plain; charset=utf-8", b"not found".to_vec()),
        },
        _ => (
            405,
            "text/plain; charset=utf-8",
            b"method not allowed".to_vec(),
        ),
    }
}

/// The request body as UTF-8, at most [`MAX_BODY_BYTES`] (413 beyond, whatever Content-Length says).
fn read_body(request: &mut Request) -> Result<String, Answer> {
    let too_large = || {
        json_answer(
            413,
            api::error_json(&format!("request body over {MAX_BODY_BYTES} bytes")),
        )
    };
    if request.body_length().is_some_and(|n| n > MAX_BODY_BYTES) {
        return Err(too_large());
    }
    let mut bytes = Vec::new();
    let reader = request.as_reader();
    if let Err(e) = reader
        .take(MAX_BODY_BYTES as u64 + 1)
        .read_to_end(&mut bytes)
    {
        return Err(json_answer(
            400,
            api::error_json(&format!("reading the body: {e}")),
        ));
    }
    if bytes.len() > MAX_BODY_BYTES {
        return Err(too_large());
    }
    String::from_utf8(bytes)
        .map_err(|_| json_answer(400, api::error_json("the body is not UTF-8 text")))
}
