//! One state request: snapshots out ([`CMD_GET_STATE`]) or in ([`CMD_SET_STATE`]), or a
//! picture ([`CMD_RENDER`], `render.rs`).
//!
//! Both payloads are `[StateEntry; count]` then the blobs end to end (`protocol::messages`).
//! A set request is checked whole before any env changes; a refusal is answered with
//! `STATUS_ERROR`, the reason in the header (cut to fit) and in full as the payload.

use super::step::{BoxError, StepState};
use crate::env::BatchEnv;
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::prelude::*;
use protocol::messages::*;
use protocol::PROTOCOL_VERSION;

pub type StateRequest = ActiveRequest<ipc::Service, [u8], StateRequestHeader, [u8], ResponseHeader>;

/// Answers one state request (errors are those of loaning or sending the reply).
pub fn handle(
    env: &mut BatchEnv,
    steps: &mut StepState,
    active: &StateRequest,
) -> Result<(), BoxError> {
    let header = *active.user_header();
    let mut response_header = ResponseHeader {
        sequence: header.sequence,
        num_envs: env.num_envs() as u32,
        ..Default::default()
    };
    let payload = answer(env, steps, &header, active.payload()).unwrap_or_else(|why| {
        response_header.status = STATUS_ERROR;
        response_header.set_message(&why);
        why.into_bytes()
    });
    let mut reply = active.loan_slice_uninit(payload.len())?;
    *reply.user_header_mut() = response_header;
    reply.write_from_slice(&payload).send()?;
    Ok(())
}

/// The reply's payload, or why the request is refused (nothing changed then).
fn answer(
    env: &mut BatchEnv,
    steps: &mut StepState,
    header: &StateRequestHeader,
    payload: &[u8],
) -> Result<Vec<u8>, String> {
    let n = env.num_envs();
    if header.protocol_version != PROTOCOL_VERSION {
        return Err(format!("state request of protocol version {} sent to a server of protocol version {PROTOCOL_VERSION}", header.protocol_version));
    }
    if header.num_envs as usize != n {
        return Err(format!(
            "state request for {} envs sent to a server of {n} envs",
            header.num_envs
        ));
    }
    if header.command == CMD_RENDER {
        return super::render::answer(env, payload);
    }
    let (entries, blobs) = StateEntry::split(payload, header.count as usize)?;
    match header.command {
        CMD_GET_STATE => {
            if let Some((i, e)) = entries
                .iter()
                .enumerate()
                .find(|(_, e)| e.env as usize >= n)
            {
                return Err(format!(
                    "entry {i} names env {}, outside [0, {}]",
                    e.env,
                    n - 1
                ));
            }
            let states: Vec<Vec<u8>> = entries
                .iter()
                .map(|e| env.get_state(e.env as usize))
                .collect();
            let mut out = Vec::with_capacity(
                entries.len() * StateEntry::SIZE + states.iter().map(Vec::len).sum::<usize>(),
            );
            for (e, blob) in entries.iter().zip(&states) {
                StateEntry {
                    env: e.env,
                    len: blob.len() as u32,
                }
                .write(&mut out);
            }
            states.iter().for_each(|blob| out.extend(blob));
            Ok(out)
        }
        CMD_SET_STATE => {
            let total: usize = entries.iter().map(|e| e.len as usize).sum();
            if total != blobs.len() {
                return Err(format!(
                    "the entries' blobs add up to {total} bytes, the payload holds {}",
                    blobs.len()
                ));
            }
            let mut rest = blobs;
            let pairs: Vec<(usize, &[u8])> = entries
                .iter()
                .map(|e| {
                    let (blob, tail) = rest.split_at(e.len as usize);
                    rest = tail;
                    (e.env as usize, blob)
                })
                .collect();
            env.set_states(&pairs).map_err(|e| e.to_string())?;
            for &(i, _) in &pairs {
                steps.restored(i, env.episode_ended(i));
            }
            Ok(Vec::new())
        }
        other => Err(format!(
            "unknown state command {other} (allowed: {CMD_GET_STATE} get, {CMD_SET_STATE} set, {CMD_RENDER} render)"
        )),
    }
}
