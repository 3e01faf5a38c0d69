//! The iceoryx2 service: one [`BatchEnv`] served in lockstep to one client at a time.
//!
//! Layouts and names are in `protocol::messages`. Per request the server loans ONE reply buffer
//! from its shared-memory pool and lets the batch write the frames and records of all N envs
//! straight into it (same-step autoreset copies only the frames of the envs that ended).
//!
//! Waiting: spin on the request queue for `spin` (optional), then block on the `to_server`
//! event in short slices; between slices the server checks SIGTERM/SIGINT, the client's process
//! (`client_pid`) and cleans dead iceoryx2 nodes. It exits on `CMD_CLOSE`, a signal, or the death
//! of the client it was started for, and drops every port and service on the way out, so its
//! shared memory disappears.

pub mod liveness;

use crate::env::{BatchEnv, EnvCommand};
use iceoryx2::prelude::*;
use protocol::messages::*;
use protocol::{EnvRecord, PROTOCOL_VERSION};
use std::error::Error;
use std::time::{Duration, Instant};

type BoxError = Box<dyn Error>;

/// Event id the client uses to say "a step request is waiting" / the server "a response is waiting".
pub const EVENT_DATA: usize = 1;
/// Event id of a handshake request or response.
pub const EVENT_HELLO: usize = 2;
/// Sent by iceoryx2 when a notifier's process died and its node was cleaned up.
pub const EVENT_NOTIFIER_DEAD: usize = 6;
/// Sent by iceoryx2 when a notifier was dropped cleanly.
pub const EVENT_NOTIFIER_DROPPED: usize = 7;

/// How many reply buffers a client may hold at once (copy=False views kept alive), plus the one in flight.
pub const MAX_BORROWED_REPLIES: usize = 4;
/// Largest handshake document (bytes).
pub const HELLO_MAX_BYTES: usize = 1 << 16;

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

fn service_name(s: &str) -> Result<ServiceName, BoxError> {
    ServiceName::new(s).map_err(|e| format!("bad service name `{s}`: {e:?}").into())
}

/// Creates the services and serves until closed; returns why it stopped.
pub fn serve(mut env: BatchEnv, opts: &ServeOptions) -> Result<ExitReason, BoxError> {
    if opts.name.is_empty() || opts.name.contains('/') {
        return Err(format!("--name `{}` must be non-empty and contain no `/`", opts.name).into());
    }
    if std::env::var_os("IOX2_LOG_LEVEL").is_none() {
        set_log_level(LogLevel::Error);
    }
    let names = ServiceNames::new(&opts.name);
    let n = env.num_envs();
    let cam = env.config().camera.clone();
    let layout = ReplyLayout::new(n, cam.width as usize, cam.height as usize);
    debug_assert_eq!(layout.frame_len, env.frame_len());

    let node_name = NodeName::new(&names.server_node).map_err(|e| format!("bad node name: {e:?}"))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()?;
    // Installs nothing new but makes a pending SIGTERM visible at once; and removes what crashed runs left behind.
    node.wait(Duration::ZERO).map_err(|_| "terminated while starting")?;
    node.try_cleanup_dead_nodes();

    let hello = node
        .service_builder(&service_name(&names.hello)?)
        .request_response::<[u8], [u8]>()
        .max_servers(1)
        .max_clients(4)
        .max_nodes(8)
        .max_active_requests_per_client(1)
        .max_loaned_requests(1)
        .max_response_buffer_size(1)
        .max_borrowed_responses_per_pending_response(1)
        .open_or_create()?;
    let hello_server = hello
        .server_builder()
        .initial_max_slice_len(HELLO_MAX_BYTES)
        .allocation_strategy(AllocationStrategy::Static)
        .max_loaned_responses_per_request(1)
        .create()
        .map_err(|e| format!("cannot serve `{}` (is another server of that name running?): {e:?}", opts.name))?;

    let step = node
        .service_builder(&service_name(&names.step)?)
        .request_response::<[EnvCommandSlot], [ReplyWord]>()
        .request_user_header::<RequestHeader>()
        .response_user_header::<ResponseHeader>()
        .max_servers(1)
        .max_clients(1)
        .max_nodes(4)
        .max_active_requests_per_client(1)
        .max_loaned_requests(1)
        .max_response_buffer_size(1)
        .max_borrowed_responses_per_pending_response(MAX_BORROWED_REPLIES)
        .open_or_create()?;
    let server = step
        .server_builder()
        .initial_max_slice_len(layout.words())
        .allocation_strategy(AllocationStrategy::Static)
        .max_loaned_responses_per_request(1)
        .create()?;

    let event = |name: &str| -> Result<_, BoxError> {
        Ok(node
            .service_builder(&service_name(name)?)
            .event()
            .max_notifiers(4)
            .max_listeners(2)
            .max_nodes(8)
            .event_id_max_value(8)
            .notifier_dead_event(EventId::new(EVENT_NOTIFIER_DEAD))
            .notifier_dropped_event(EventId::new(EVENT_NOTIFIER_DROPPED))
            .open_or_create()?)
    };
    let to_server = event(&names.to_server)?;
    let to_client = event(&names.to_client)?;
    let listener = to_server.listener_builder().create()?;
    let notifier = to_client.notifier_builder().create()?;

    // The track's centre line for the client's top view, from the one track model (≤ 1000 points, 0.1 mm).
    let track = env.track();
    let centre_line: Vec<[f64; 2]> = track
        .sample_centre_line((track.length() / 1000.0).max(0.02))
        .iter()
        .map(|p| [(p.x * 1e4).round() / 1e4, (p.y * 1e4).round() / 1e4])
        .collect();
    // The reference law's parameters as built (law, effective horizon, gain), or null without one.
    let reference = env.reference().map(|law| law.describe());
    let mut constants = wire_constants();
    for (name, id) in [("EVENT_DATA", EVENT_DATA), ("EVENT_HELLO", EVENT_HELLO), ("EVENT_NOTIFIER_DEAD", EVENT_NOTIFIER_DEAD), ("EVENT_NOTIFIER_DROPPED", EVENT_NOTIFIER_DROPPED)] {
        constants[name] = id.into();
    }
    let hello_doc = serde_json::json!({
        "ok": true,
        "protocol_version": PROTOCOL_VERSION,
        "server": format!("sim-server {}", env!("CARGO_PKG_VERSION")),
        "server_pid": std::process::id(),
        "num_envs": n,
        "config": env.config(),
        "reference": reference,
        "reference_k": reference.as_ref().and_then(|r| r.get("k")),
        "track_length_m": track.length(),
        "layout": layout,
        "record_fields": record_fields(),
        "sizes": struct_sizes(),
        "constants": constants,
        "services": names,
        "max_borrowed_replies": MAX_BORROWED_REPLIES,
        "track_centre_line": centre_line,
        "track_closed": track.is_closed(),
    });

    let mut watch = liveness::Watch::new(opts.client_pid);
    let mut state = StepState::new(n, layout.clone());
    if opts.verbose {
        eprintln!("sim-server: serving `{}`: {n} envs at {}x{} (pid {})", opts.name, cam.width, cam.height, std::process::id());
    }

    let slice = Duration::from_millis(50);
    let mut last_cleanup = Instant::now();
    loop {
        // 1. Work that is already there.
        if let Some(active) = server.receive()? {
            let close = state.handle(&mut env, &active)?;
            drop(active);
            notifier.notify_with_custom_event_id(EventId::new(EVENT_DATA))?;
            if close {
                return finish(&node, ExitReason::Closed);
            }
            continue;
        }
        if let Some(active) = hello_server.receive()? {
            let reply = hello_reply(&hello_doc, active.payload());
            let bytes = reply.as_bytes();
            let response = active.loan_slice_uninit(bytes.len())?;
            response.write_from_slice(bytes).send()?;
            drop(active);
            notifier.notify_with_custom_event_id(EventId::new(EVENT_HELLO))?;
            continue;
        }
        // 2. Optionally spin for the next request.
        if !opts.spin.is_zero() {
            let until = Instant::now() + opts.spin;
            let mut ready = false;
            while Instant::now() < until {
                if server.has_requests()? {
                    ready = true;
                    break;
                }
                std::hint::spin_loop();
            }
            if ready {
                continue;
            }
        }
        // 3. Block on the event in short slices; drain stale notifications first so none is lost.
        listener.try_wait(|_| {})?;
        if server.has_requests()? || hello_server.has_requests()? {
            continue;
        }
        let _ = listener.timed_wait(|_| {}, slice);
        if node.wait(Duration::ZERO).is_err() {
            return finish(&node, ExitReason::Signal);
        }
        if let Some(why) = watch.client_gone() {
            return finish(&node, ExitReason::ClientGone(why));
        }
        if last_cleanup.elapsed() > Duration::from_millis(500) {
            node.try_cleanup_dead_nodes();
            last_cleanup = Instant::now();
        }
    }
}

/// Leaves the loop: clean up dead clients' resources too, so nothing stays in /dev/shm.
fn finish(node: &Node<ipc::Service>, why: ExitReason) -> Result<ExitReason, BoxError> {
    node.try_cleanup_dead_nodes();
    Ok(why)
}

/// The server's answer to a handshake document.
pub fn hello_reply(doc: &serde_json::Value, request: &[u8]) -> String {
    let refuse = |msg: String| serde_json::json!({"ok": false, "protocol_version": PROTOCOL_VERSION, "error": msg}).to_string();
    let parsed: serde_json::Value = match std::str::from_utf8(request).ok().and_then(|t| serde_json::from_str(t).ok()) {
        Some(v) => v,
        None => return refuse("the handshake request is not a JSON document".into()),
    };
    match parsed.get("protocol_version").and_then(|v| v.as_u64()) {
        Some(v) if v == PROTOCOL_VERSION as u64 => doc.to_string(),
        Some(v) => refuse(format!(
            "protocol version mismatch: this server speaks protocol version {PROTOCOL_VERSION}, the client speaks protocol version {v}; \
             use a client and a server from the same release"
        )),
        None => refuse(format!("the handshake names no protocol_version (this server speaks protocol version {PROTOCOL_VERSION})")),
    }
}

/// Per-env bookkeeping of the autoreset modes, and reusable command buffers.
struct StepState {
    layout: ReplyLayout,
    commands: Vec<EnvCommand>,
    second: Vec<EnvCommand>,
    flags: Vec<u8>,
    /// NEXT_STEP: the env ended its episode in the previous step and resets instead of stepping.
    pending_reset: Vec<bool>,
    /// Start of the last reply buffer sent with STATUS_OK (in this process's own mapping of its pool).
    last_reply: Option<*const u8>,
}

impl StepState {
    fn new(n: usize, layout: ReplyLayout) -> Self {
        Self {
            layout,
            commands: vec![EnvCommand::Keep; n],
            second: vec![EnvCommand::Keep; n],
            flags: vec![0; n],
            pending_reset: vec![false; n],
            last_reply: None,
        }
    }

    /// Answers one step request; returns true for `CMD_CLOSE`.
    fn handle(
        &mut self,
        env: &mut BatchEnv,
        active: &iceoryx2::active_request::ActiveRequest<ipc::Service, [EnvCommandSlot], RequestHeader, [ReplyWord], ResponseHeader>,
    ) -> Result<bool, BoxError> {
        let header = *active.user_header();
        let slots = active.payload();
        let mut response = active.loan_slice_uninit(self.layout.words())?;
        let out = response.user_header_mut();
        *out = ResponseHeader { sequence: header.sequence, num_envs: self.layout.num_envs as u32, ..Default::default() };

        let refusal = if header.protocol_version != PROTOCOL_VERSION {
            Some(format!("request of protocol version {} sent to a server of protocol version {PROTOCOL_VERSION}", header.protocol_version))
        } else if header.num_envs as usize != self.layout.num_envs || slots.len() != self.layout.num_envs {
            Some(format!("request for {} envs ({} slots) sent to a server of {} envs", header.num_envs, slots.len(), self.layout.num_envs))
        } else if header.command == CMD_CLOSE {
            let response = unsafe { response.assume_init() };
            response.send()?;
            return Ok(true);
        } else if header.command != CMD_APPLY {
            Some(format!("unknown command {}", header.command))
        } else if header.autoreset_mode > AUTORESET_DISABLED {
            Some(format!("unknown autoreset mode {}", header.autoreset_mode))
        } else {
            None
        };
        if let Some(text) = refusal {
            response.user_header_mut().status = STATUS_ERROR;
            response.user_header_mut().set_message(&text);
            unsafe { response.assume_init() }.send()?;
            return Ok(false);
        }

        // SAFETY: the reply is a `[ReplyWord]` of `layout.total_bytes` bytes in shared memory that
        // only this process writes. Its bytes always hold values (the pages are zeroed when the pool
        // is created), so treating the buffer as initialised bytes is sound for u8 and for EnvRecord
        // (plain old data of integers and floats, every bit pattern valid). Regions are disjoint
        // and 8-byte aligned (the slice is 8-aligned, offsets are multiples of 64).
        let payload = response.payload_mut();
        let base = payload.as_mut_ptr() as *mut u8;
        let l = &self.layout;
        let (n, fl) = (l.num_envs, l.frame_len);
        let (frames, records, final_frames, final_records, flags_out) = unsafe {
            (
                std::slice::from_raw_parts_mut(base.add(l.frames_offset), n * fl),
                std::slice::from_raw_parts_mut(base.add(l.records_offset) as *mut EnvRecord, n),
                std::slice::from_raw_parts_mut(base.add(l.final_frames_offset), n * fl),
                std::slice::from_raw_parts_mut(base.add(l.final_records_offset) as *mut EnvRecord, n),
                std::slice::from_raw_parts_mut(base.add(l.flags_offset), n),
            )
        };

        let mode = header.autoreset_mode;
        let mut any_keep = false;
        for (i, slot) in slots.iter().enumerate() {
            self.flags[i] = 0;
            self.commands[i] = match slot.op {
                OP_STEP if mode == AUTORESET_NEXT_STEP && self.pending_reset[i] => {
                    self.flags[i] = FLAG_RESET;
                    EnvCommand::Reset { seed: None }
                }
                OP_STEP => EnvCommand::Step { omega: slot.omega, v: (slot.use_v != 0).then_some(slot.v), pan: (slot.use_pan != 0).then_some(slot.pan) },
                OP_RESET => {
                    self.flags[i] = FLAG_RESET;
                    EnvCommand::Reset { seed: (slot.has_seed != 0).then_some(slot.seed) }
                }
                OP_KEEP => {
                    any_keep = true;
                    EnvCommand::Keep
                }
                other => {
                    response.user_header_mut().status = STATUS_ERROR;
                    response.user_header_mut().set_message(&format!("actions[{i}]: unknown op {other}"));
                    unsafe { response.assume_init() }.send()?;
                    return Ok(false);
                }
            };
        }
        if let Err(e) = env.apply(&self.commands, frames, records) {
            response.user_header_mut().status = STATUS_ERROR;
            response.user_header_mut().set_message(&e.to_string());
            unsafe { response.assume_init() }.send()?;
            return Ok(false);
        }
        // A kept env shows what the last reply showed. That buffer was only ever written by this
        // process and is not re-loaned before this one is sent: copy the kept envs across
        // (when the pool handed out the same buffer again, there is nothing to do).
        if any_keep {
            if let Some(prev) = self.last_reply.filter(|&p| p != base as *const u8) {
                for (i, cmd) in self.commands.iter().enumerate() {
                    if *cmd == EnvCommand::Keep {
                        unsafe {
                            std::ptr::copy_nonoverlapping(prev.add(l.frames_offset + i * fl), frames.as_mut_ptr().add(i * fl), fl);
                            records[i] = *(prev.add(l.records_offset) as *const EnvRecord).add(i);
                        }
                    }
                }
            }
        }
        let mut any_final = false;
        for i in 0..n {
            let stepped = matches!(self.commands[i], EnvCommand::Step { .. });
            let done = stepped && (records[i].terminated != 0 || records[i].truncated != 0);
            self.second[i] = EnvCommand::Keep;
            match self.commands[i] {
                EnvCommand::Reset { .. } => self.pending_reset[i] = false,
                EnvCommand::Step { .. } if mode == AUTORESET_NEXT_STEP => self.pending_reset[i] = done,
                EnvCommand::Step { .. } if mode == AUTORESET_SAME_STEP && done => {
                    final_frames[i * fl..(i + 1) * fl].copy_from_slice(&frames[i * fl..(i + 1) * fl]);
                    final_records[i] = records[i];
                    self.flags[i] |= FLAG_FINAL;
                    self.second[i] = EnvCommand::Reset { seed: None };
                    any_final = true;
                }
                _ => {}
            }
        }
        if any_final {
            env.apply(&self.second, frames, records)?;
        }
        flags_out.copy_from_slice(&self.flags);
        self.last_reply = Some(base as *const u8);
        unsafe { response.assume_init() }.send()?;
        Ok(false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn handshake_refuses_another_version_naming_both() {
        let doc = serde_json::json!({"ok": true, "protocol_version": PROTOCOL_VERSION});
        let ok: serde_json::Value = serde_json::from_str(&hello_reply(&doc, format!(r#"{{"protocol_version": {PROTOCOL_VERSION}}}"#).as_bytes())).unwrap();
        assert_eq!(ok["ok"], true);
        let refused: serde_json::Value = serde_json::from_str(&hello_reply(&doc, br#"{"protocol_version": 7}"#)).unwrap();
        assert_eq!(refused["ok"], false);
        let msg = refused["error"].as_str().unwrap();
        assert!(msg.contains(&format!("protocol version {PROTOCOL_VERSION}")) && msg.contains("protocol version 7"), "{msg}");
        let garbage: serde_json::Value = serde_json::from_str(&hello_reply(&doc, b"\xff")).unwrap();
        assert_eq!(garbage["ok"], false);
    }
}
