//! The iceoryx2 service: one [`BatchEnv`] served in lockstep to one client at a time.
//!
//! Layouts and names are in `protocol::messages`. Per request the server loans ONE reply buffer
//! from its shared-memory pool and lets the batch write the frames and records of all N envs
//! straight into it (same-step autoreset copies only the frames of the envs that ended).
//!
//! Waiting: spin on the request queue for `spin` (optional), then block on the `to_server`
//! event in short slices; between slices the server checks SIGTERM/SIGINT, the client's process
//! (`client_pid`) and, when no client started it, cleans dead iceoryx2 nodes. It exits on `CMD_CLOSE`, a signal, or the death
//! of the client it was started for, and drops every port and service on the way out, so its
//! shared memory disappears. Every file lives in this user's namespace (`namespace.rs`).

pub mod hello;
pub mod liveness;
pub mod namespace;
pub mod ports;
pub mod render;
pub mod state;
pub mod step;

use crate::env::BatchEnv;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use ports::Ports;
use protocol::messages::*;
use std::time::{Duration, Instant};
use step::{BoxError, Outcome, StepState};

pub use ports::MAX_BORROWED_REPLIES;

#[derive(Clone, Debug)]
pub struct ServeOptions {
    /// The instance name: services are `linefollow/NAME/...`.
    pub name: String,
    /// Busy-poll this long for the next request before blocking.
    pub spin: Duration,
    /// Exit when this process is gone (the client that started the server).
    pub client_pid: Option<u32>,
    /// Print one line when ready (the client waits for the services, not for this line).
    pub verbose: bool,
}

/// Why the server loop ended.
#[derive(Clone, Debug, PartialEq)]
pub enum ExitReason {
    Closed,
    Signal,
    ClientGone(String),
}

/// Length of one blocking wait; between waits the server checks signals and its client.
const WAIT_SLICE: Duration = Duration::from_millis(50);
/// How often a server started alone cleans up dead nodes (crashed clients) while serving, so a
/// killed client's port never blocks the next one. A server started by its client leaves that to
/// its exit and the clients' `close()`: each cleanup scans every node on the machine, and N idle
/// servers scanning N nodes twice a second took half a core at N = 24.
const CLEANUP_EVERY: Duration = Duration::from_millis(500);
/// How long an exiting server keeps trying to clean up after dead clients.
const EXIT_CLEANUP_LIMIT: Duration = Duration::from_millis(1000);

/// Creates the services and serves until closed; returns why it stopped.
pub fn serve(mut env: BatchEnv, opts: &ServeOptions) -> Result<ExitReason, BoxError> {
    if opts.name.is_empty() || opts.name.contains('/') {
        return Err(format!(
            "--name `{}` must be non-empty and contain no `/`",
            opts.name
        )
        .into());
    }
    if std::env::var_os("IOX2_LOG_LEVEL").is_none() {
        set_log_level(LogLevel::Error);
    }
    let names = ServiceNames::new(&opts.name);
    let cam = env.config().camera.clone();
    let layout = ReplyLayout::new(env.num_envs(), cam.width as usize, cam.height as usize);
    debug_assert_eq!(layout.frame_len, env.frame_len());

    let namespace = namespace::current();
    let config = namespace::config_for(&namespace)?;
    let hello_doc = hello::document(&env, &layout, &names, &namespace, MAX_BORROWED_REPLIES);
    // A long track list makes a long handshake: room for it (and for a refusal) in every case.
    let hello_bytes = hello::HELLO_MAX_BYTES.max(hello_doc.to_string().len() + 1024);
    let ports = Ports::open(&config, &names, &opts.name, layout.words(), hello_bytes)?;
    if opts.verbose {
        eprintln!(
            "sim-server: serving `{}`: {} envs at {}x{} (pid {})",
            opts.name,
            env.num_envs(),
            cam.width,
            cam.height,
            std::process::id()
        );
    }
    let why = serve_loop(&ports, &mut env, StepState::new(layout), &hello_doc, opts);
    let client_gone = matches!(why, Ok(ExitReason::ClientGone(_)));
    clean_dead_nodes_before_exit(&ports, &config, &names, client_gone);
    why
}

/// Leaving: clean up dead clients' resources too, so nothing stays in /dev/shm. One pass may
/// miss a client that was killed a moment ago: its process can already look gone while its last
/// threads still hold the node's lock, so iceoryx2 still sees the node alive (and while it is
/// registered our services outlive us). After the client's death, wait briefly until no node of
/// one of our clients is left; otherwise until no node is dead.
fn clean_dead_nodes_before_exit(
    ports: &Ports,
    config: &Config,
    names: &ServiceNames,
    client_gone: bool,
) {
    let until = Instant::now() + EXIT_CLEANUP_LIMIT;
    loop {
        ports
            .node
            .blocking_cleanup_dead_nodes(Duration::from_millis(100));
        let mut waiting_for = 0;
        let _ = Node::<ipc::Service>::list(config, |state| {
            let ours = |view: &dyn NodeView| {
                view.details()
                    .as_ref()
                    .is_some_and(|d| d.name().as_str().starts_with(&names.client_node_prefix))
            };
            waiting_for += match &state {
                NodeState::Dead(_) => 1,
                NodeState::Alive(view) if client_gone && ours(view) => 1,
                _ => 0,
            };
            CallbackProgression::Continue
        });
        if waiting_for == 0 || Instant::now() > until {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Answers requests until a close, a signal or the client's death.
fn serve_loop(
    ports: &Ports,
    env: &mut BatchEnv,
    mut state: StepState,
    hello_doc: &serde_json::Value,
    opts: &ServeOptions,
) -> Result<ExitReason, BoxError> {
    let mut watch = liveness::Watch::new(opts.client_pid);
    let mut last_cleanup = Instant::now();
    loop {
        // 1. Work that is already there.
        if let Some(active) = ports.step.receive()? {
            let outcome = reply_or_log(state.handle(env, &active), opts);
            drop(active);
            ports.notify(EVENT_DATA)?;
            if outcome == Outcome::Close {
                return Ok(ExitReason::Closed);
            }
            continue;
        }
        if let Some(active) = ports.state.receive()? {
            reply_or_log(
                state::handle(env, &mut state, &active).map(|()| Outcome::Continue),
                opts,
            );
            drop(active);
            ports.notify(EVENT_STATE)?;
            continue;
        }
        if let Some(active) = ports.hello.receive()? {
            let text = hello::reply(hello_doc, active.payload());
            let sent = active
                .loan_slice_uninit(text.len())
                .map_err(BoxError::from)
                .and_then(|r| Ok(r.write_from_slice(text.as_bytes()).send()?));
            reply_or_log(sent.map(|()| Outcome::Continue), opts);
            drop(active);
            ports.notify(EVENT_HELLO)?;
            continue;
        }
        // 2. Optionally spin for the next request.
        if spin_for_request(ports, opts.spin)? {
            continue;
        }
        // 3. Block on the event in short slices; drain stale notifications first so none is lost.
        ports.listener.try_wait(|_| {})?;
        if ports.step.has_requests()?
            || ports.hello.has_requests()?
            || ports.state.has_requests()?
        {
            continue;
        }
        let _ = ports.listener.timed_wait(|_| {}, WAIT_SLICE);
        if ports.node.wait(Duration::ZERO).is_err() {
            return Ok(ExitReason::Signal);
        }
        if let Some(why) = watch.client_gone() {
            return Ok(ExitReason::ClientGone(why));
        }
        if opts.client_pid.is_none() && last_cleanup.elapsed() > CLEANUP_EVERY {
            ports.node.try_cleanup_dead_nodes();
            last_cleanup = Instant::now();
        }
    }
}

/// A reply that could not be loaned or sent is the client's loss (it went away, or holds every
/// buffer), never a reason for the server to stop serving: say so and go on.
fn reply_or_log(result: Result<Outcome, BoxError>, opts: &ServeOptions) -> Outcome {
    result.unwrap_or_else(|e| {
        if opts.verbose {
            eprintln!("sim-server: `{}`: a reply was dropped: {e}", opts.name);
        }
        Outcome::Continue
    })
}

/// Busy-polls up to `spin` for a step request; true when one is there.
fn spin_for_request(ports: &Ports, spin: Duration) -> Result<bool, BoxError> {
    if spin.is_zero() {
        return Ok(false);
    }
    let until = Instant::now() + spin;
    while Instant::now() < until {
        if ports.step.has_requests()? {
            return Ok(true);
        }
        std::hint::spin_loop();
    }
    Ok(false)
}
