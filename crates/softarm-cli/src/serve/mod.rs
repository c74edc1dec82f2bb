//! `softarm serve`: a local browser viewer of the arm's statics. The page (HTML/JS/CSS embedded in
//! the binary, no network access needed) calls the JSON API of [`api`], documented in
//! `docs/api.md`; this module holds the HTTP side: binding, routing and the limits that keep one
//! client from stopping the server.
//!
//! The stack: hyper's HTTP/1 connections on a tokio runtime (header read timeout), tower-http's
//! request-body limit, body read timeout and whole-request timeout, tower's concurrency limit with
//! load shedding on all requests, and an axum router. Computations run on tokio's blocking pool
//! behind a bounded queue (`ComputeGate`), so the async workers keep accepting connections while
//! the cores solve.

pub mod api;

use std::error::Error as StdError;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use axum::body::Body;
use axum::extract::State;
use axum::http::{header, HeaderValue, Method, Response, StatusCode, Uri};
use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tower::limit::GlobalConcurrencyLimitLayer;
use tower::{BoxError, ServiceBuilder};
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::timeout::{RequestBodyTimeoutLayer, TimeoutError, TimeoutLayer};

pub use api::Robots;

/// Largest accepted request body \[bytes\]; larger bodies get 413 (a declared Content-Length
/// beyond it is refused before any of the body is read).
pub const MAX_BODY_BYTES: usize = 1 << 20;
/// A client must send a request's whole head (request line and headers) within this time, and a
/// kept-alive connection that sends nothing for this long is closed.
pub const HEADER_READ_TIMEOUT: Duration = Duration::from_secs(5);
/// Longest pause between two pieces of a request body; then 408.
pub const BODY_READ_TIMEOUT: Duration = Duration::from_secs(5);
/// Longest time from a request's head to its answer (a body trickled in slowly included); then 408.
pub const REQUEST_TIMEOUT: Duration = Duration::from_secs(10);
/// Requests handled at once (each may hold a body of up to [`MAX_BODY_BYTES`]); more get 503.
pub const MAX_REQUESTS_IN_FLIGHT: usize = 256;
/// Open connections; further clients wait in the kernel's accept queue until one closes.
pub const MAX_CONNECTIONS: usize = 1024;
/// Connections the kernel holds for the server before it accepts them.
pub const ACCEPT_BACKLOG: u32 = 1024;
/// Computations admitted at once, running or waiting for a slot; more get 503 at once.
pub const MAX_QUEUED_COMPUTATIONS: usize = 64;
/// Longest wait of an admitted computation for a free slot; then 503.
pub const MAX_QUEUE_WAIT: Duration = Duration::from_secs(5);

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
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    let listener = {
        let _entered = runtime.enter();
        listen(options.bind, options.port)
            .with_context(|| format!("cannot listen on {}:{}", options.bind, options.port))?
    };
    let addr = listener
        .local_addr()
        .context("the server has no local address")?;
    {
        // A closed or full stdout must not stop the server (println! would panic): the URL line
        // is lost then, the server runs on.
        use std::io::Write;
        let mut stdout = std::io::stdout().lock();
        let _ = writeln!(
            stdout,
            "softarm viewer: http://{addr}/  (robot {}; Ctrl-C stops)",
            options.robot
        );
        let _ = stdout.flush();
    }
    let app = Arc::new(App {
        robots,
        gate: ComputeGate::new(computation_slots(), MAX_QUEUED_COMPUTATIONS, MAX_QUEUE_WAIT),
    });
    runtime.block_on(accept_loop(listener, app));
    Ok(ExitCode::SUCCESS)
}

/// A listener on the first address `bind` resolves to, with an accept backlog of
/// [`ACCEPT_BACKLOG`] (std's and tokio's `bind` use 128: a burst of more connections would have
/// some dropped and retried by the clients a second or more later).
fn listen(bind: &str, port: u16) -> std::io::Result<tokio::net::TcpListener> {
    use std::net::ToSocketAddrs;
    let mut last = None;
    for addr in (bind, port).to_socket_addrs()? {
        let socket = if addr.is_ipv4() {
            tokio::net::TcpSocket::new_v4()?
        } else {
            tokio::net::TcpSocket::new_v6()?
        };
        match socket
            .bind(addr)
            .and_then(|()| socket.listen(ACCEPT_BACKLOG))
        {
            Ok(listener) => return Ok(listener),
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, "no address to bind")
    }))
}

/// Computations running at once: twice the cores (at least 4), so that a quick request shares
/// the cores with long ones instead of queueing behind them; the request-size limits keep each
/// computation to a fraction of a second of CPU.
fn computation_slots() -> usize {
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    (2 * cores).max(4)
}

/// Accepts connections for ever, each served on its own task with the request stack.
async fn accept_loop(listener: tokio::net::TcpListener, app: Arc<App>) {
    let router = Router::new().fallback(route).with_state(app);
    let stack = ServiceBuilder::new()
        .map_result(overloaded_to_503)
        .map_response(json_errors)
        .load_shed()
        .layer(GlobalConcurrencyLimitLayer::new(MAX_REQUESTS_IN_FLIGHT))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            REQUEST_TIMEOUT,
        ))
        .map_response(|r: Response<_>| r.map(Body::new))
        .layer(RequestBodyTimeoutLayer::new(BODY_READ_TIMEOUT))
        .layer(RequestBodyLimitLayer::new(MAX_BODY_BYTES))
        .service(router);
    let connections = Arc::new(Semaphore::new(MAX_CONNECTIONS));
    loop {
        let Ok(permit) = Arc::clone(&connections).acquire_owned().await else {
            return;
        };
        let stream = match listener.accept().await {
            Ok((stream, _)) => stream,
            Err(_) => {
                // Out of file descriptors or a connection reset before it was accepted: pause
                // rather than spin, then go on accepting.
                tokio::time::sleep(Duration::from_millis(20)).await;
                continue;
            }
        };
        // No Nagle: a response's head and body may leave in two writes, and on a kept-alive
        // connection the body would wait for the client's delayed ACK (40 ms on Linux).
        let _ = stream.set_nodelay(true);
        let service = TowerToHyperService::new(stack.clone());
        tokio::spawn(async move {
            let _permit = permit;
            // The client may go away or time out mid-request: nothing to report.
            let _ = hyper::server::conn::http1::Builder::new()
                .timer(TokioTimer::new())
                .header_read_timeout(HEADER_READ_TIMEOUT)
                .serve_connection(TokioIo::new(stream), service)
                .await;
        });
    }
}

/// Load shedding's "overloaded" is the only error of the stack under it: a 503, not a reset.
fn overloaded_to_503(result: Result<Response<Body>, BoxError>) -> Result<Response<Body>, BoxError> {
    Ok(result.unwrap_or_else(|_| {
        answer(
            StatusCode::SERVICE_UNAVAILABLE,
            JSON,
            api::error_json("server busy: too many requests at once, try again"),
        )
    }))
}

/// The state of the request handler.
struct App {
    robots: Arc<Robots>,
    gate: ComputeGate,
}

/// Admission of computations: at most `queue` admitted (running or waiting), at most `slots`
/// running on tokio's blocking pool. The permits go into the blocking task, so a computation whose
/// request timed out still counts until it has actually finished.
struct ComputeGate {
    queue: Arc<Semaphore>,
    slots: Arc<Semaphore>,
    max_wait: Duration,
}

impl ComputeGate {
    fn new(slots: usize, queue: usize, max_wait: Duration) -> ComputeGate {
        ComputeGate {
            queue: Arc::new(Semaphore::new(queue.max(slots))),
            slots: Arc::new(Semaphore::new(slots)),
            max_wait,
        }
    }

    /// Runs `job` on the blocking pool once admitted: `Err(503 answer)` when the queue is full or
    /// no slot frees up in time; `Ok(None)` when the job panicked.
    async fn run<T: Send + 'static>(
        &self,
        job: impl FnOnce() -> T + Send + 'static,
    ) -> Result<Option<T>, Response<Body>> {
        let busy = |why: &str| {
            answer(
                StatusCode::SERVICE_UNAVAILABLE,
                JSON,
                api::error_json(&format!("server busy: {why}, try again")),
            )
        };
        let Ok(queued) = Arc::clone(&self.queue).try_acquire_owned() else {
            return Err(busy(&format!(
                "{MAX_QUEUED_COMPUTATIONS} computations already queued"
            )));
        };
        let running: OwnedSemaphorePermit = match tokio::time::timeout(
            self.max_wait,
            Arc::clone(&self.slots).acquire_owned(),
        )
        .await
        {
            Ok(Ok(permit)) => permit,
            _ => {
                return Err(busy(&format!(
                    "no free computation slot within {} s",
                    self.max_wait.as_secs()
                )))
            }
        };
        let task = tokio::task::spawn_blocking(move || {
            let _permits = (queued, running);
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(job)).ok()
        });
        Ok(task.await.ok().flatten())
    }
}

const JSON: &str = "application/json";
const TEXT: &str = "text/plain; charset=utf-8";

/// A whole answer: always Content-Length (never chunked), never cached.
fn answer(status: StatusCode, content_type: &'static str, body: impl Into<Body>) -> Response<Body> {
    let mut response = Response::new(body.into());
    *response.status_mut() = status;
    let headers = response.headers_mut();
    headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    response
}

/// The 408 and 413 of the tower layers in the API's `{"error": …}` shape.
fn json_errors(response: Response<Body>) -> Response<Body> {
    let is_json = response
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes() == JSON.as_bytes());
    match response.status() {
        StatusCode::REQUEST_TIMEOUT if !is_json => answer(
            StatusCode::REQUEST_TIMEOUT,
            JSON,
            api::error_json(&format!(
                "request not complete within {} s",
                REQUEST_TIMEOUT.as_secs()
            )),
        ),
        StatusCode::PAYLOAD_TOO_LARGE if !is_json => too_large(),
        _ => response,
    }
}

fn too_large() -> Response<Body> {
    answer(
        StatusCode::PAYLOAD_TOO_LARGE,
        JSON,
        api::error_json(&format!("request body over {MAX_BODY_BYTES} bytes")),
    )
}

/// The computing endpoints (the handlers of [`Robots`]).
#[derive(Clone, Copy)]
enum Endpoint {
    Describe,
    Forward,
    Inverse,
    InverseBounded,
    Workspace,
    Section,
}

impl Endpoint {
    fn of(path: &str) -> Option<Endpoint> {
        match path {
            "/api/robot" => Some(Endpoint::Describe),
            "/api/forward" => Some(Endpoint::Forward),
            "/api/inverse" => Some(Endpoint::Inverse),
            "/api/inverse_bounded" => Some(Endpoint::InverseBounded),
            "/api/workspace" => Some(Endpoint::Workspace),
            "/api/section" => Some(Endpoint::Section),
            _ => None,
        }
    }

    fn call(self, robots: &Robots, body: &str) -> Result<String, String> {
        match self {
            Endpoint::Describe => robots.describe(body),
            Endpoint::Forward => robots.forward(body),
            Endpoint::Inverse => robots.inverse(body),
            Endpoint::InverseBounded => robots.inverse_bounded(body),
            Endpoint::Workspace => robots.workspace(body),
            Endpoint::Section => robots.section(body),
        }
    }
}

/// Every request: the API under `/api/`, the embedded page elsewhere.
async fn route(
    State(app): State<Arc<App>>,
    method: Method,
    uri: Uri,
    body: Body,
) -> Response<Body> {
    let path = uri.path();
    match (&method, path) {
        (&Method::GET, "/api/robots") => answer(StatusCode::OK, JSON, app.robots.list_json()),
        (&Method::POST, path) if path.starts_with("/api/") => {
            let body = match read_body(body).await {
                Ok(b) => b,
                Err(answer) => return answer,
            };
            let Some(endpoint) = Endpoint::of(path) else {
                return answer(
                    StatusCode::NOT_FOUND,
                    JSON,
                    api::error_json("no such endpoint"),
                );
            };
            let robots = Arc::clone(&app.robots);
            match app.gate.run(move || endpoint.call(&robots, &body)).await {
                Ok(Some(Ok(json))) => answer(StatusCode::OK, JSON, json),
                Ok(Some(Err(message))) => {
                    answer(StatusCode::BAD_REQUEST, JSON, api::error_json(&message))
                }
                Ok(None) => answer(
                    StatusCode::INTERNAL_SERVER_ERROR,
                    JSON,
                    api::error_json("internal error"),
                ),
                Err(busy) => busy,
            }
        }
        (_, path) if path.starts_with("/api/") => answer(
            StatusCode::METHOD_NOT_ALLOWED,
            JSON,
            api::error_json("use POST (GET only for /api/robots)"),
        ),
        (&Method::GET | &Method::HEAD, path) => match ASSETS.iter().find(|(p, _, _)| *p == path) {
            Some((_, content_type, body)) => answer(StatusCode::OK, content_type, *body),
            None => answer(StatusCode::NOT_FOUND, TEXT, "not found"),
        },
        _ => answer(StatusCode::METHOD_NOT_ALLOWED, TEXT, "method not allowed"),
    }
}

/// The request body as UTF-8, at most [`MAX_BODY_BYTES`] (413 beyond, whatever Content-Length
/// says; 408 when the client stops sending).
async fn read_body(body: Body) -> Result<String, Response<Body>> {
    let bytes = match axum::body::to_bytes(body, MAX_BODY_BYTES).await {
        Ok(bytes) => bytes,
        Err(e) => {
            let e = e.into_inner();
            return Err(if caused_by::<http_body_util::LengthLimitError>(&*e) {
                too_large()
            } else if caused_by::<TimeoutError>(&*e) {
                answer(
                    StatusCode::REQUEST_TIMEOUT,
                    JSON,
                    api::error_json(&format!(
                        "no body data for {} s",
                        BODY_READ_TIMEOUT.as_secs()
                    )),
                )
            } else {
                answer(
                    StatusCode::BAD_REQUEST,
                    JSON,
                    api::error_json(&format!("reading the body: {e}")),
                )
            });
        }
    };
    String::from_utf8(bytes.into()).map_err(|_| {
        answer(
            StatusCode::BAD_REQUEST,
            JSON,
            api::error_json("the body is not UTF-8 text"),
        )
    })
}

/// Whether `e` or one of its sources is an `E`.
fn caused_by<E: StdError + 'static>(e: &(dyn StdError + 'static)) -> bool {
    let mut next = Some(e);
    while let Some(e) = next {
        if e.is::<E>() {
            return true;
        }
        next = e.source();
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// Waits (at most 10 s) until `done()` holds.
    async fn until(done: impl Fn() -> bool) {
        let start = Instant::now();
        while !done() {
            assert!(start.elapsed() < Duration::from_secs(10), "timed out");
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }

    async fn status_and_text(response: Response<Body>) -> (StatusCode, String) {
        let status = response.status();
        let bytes = axum::body::to_bytes(response.into_body(), 1 << 16)
            .await
            .unwrap();
        (status, String::from_utf8(bytes.to_vec()).unwrap())
    }

    /// One slot and two places: the first job runs, the second waits for the slot and gets 503
    /// after the wait limit, a third is refused at once; a panicking job is `None` (a 500) and
    /// frees its slot.
    #[test]
    fn the_gate_bounds_running_and_queued_computations() {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap();
        runtime.block_on(async {
            let gate = Arc::new(ComputeGate::new(1, 2, Duration::from_millis(300)));
            let (release, hold) = std::sync::mpsc::channel::<()>();
            let g = Arc::clone(&gate);
            let first = tokio::spawn(async move {
                g.run(move || {
                    hold.recv_timeout(Duration::from_secs(10)).unwrap();
                    1
                })
                .await
            });
            until(|| gate.slots.available_permits() == 0).await;
            let g = Arc::clone(&gate);
            let second = tokio::spawn(async move { g.run(|| 2).await });
            until(|| gate.queue.available_permits() == 0).await;

            let start = Instant::now();
            let third = gate.run(|| 3).await.unwrap_err();
            assert!(start.elapsed() < Duration::from_millis(250));
            let (status, text) = status_and_text(third).await;
            assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE);
            assert!(text.contains("already queued"), "{text}");

            let (status, text) = status_and_text(second.await.unwrap().unwrap_err()).await;
            assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE);
            assert!(text.contains("no free computation slot"), "{text}");

            release.send(()).unwrap();
            assert_eq!(first.await.unwrap().unwrap(), Some(1));
            let panicked = gate.run(|| -> i32 { panic!("a computation panics") }).await;
            assert_eq!(panicked.unwrap(), None);
            assert_eq!(gate.run(|| 4).await.unwrap(), Some(4));
            assert_eq!(gate.slots.available_permits(), 1);
            assert_eq!(gate.queue.available_permits(), 2);
        });
    }
}
