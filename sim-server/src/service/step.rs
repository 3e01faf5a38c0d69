//! One step request: check it, turn its slots into env commands, let the batch write the reply.
//!
//! A refused request changes nothing (no env is touched) and is answered with `STATUS_ERROR` and
//! a message; every request gets exactly one reply.

use crate::env::{BatchEnv, EnvCommand};
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::prelude::*;
use iceoryx2::response_mut_uninit::ResponseMutUninit;
use protocol::messages::*;
use protocol::{EnvRecord, PROTOCOL_VERSION};
use std::mem::MaybeUninit;

pub type StepRequest =
    ActiveRequest<ipc::Service, [EnvCommandSlot], RequestHeader, [ReplyWord], ResponseHeader>;
type ReplyBuffer = ResponseMutUninit<ipc::Service, [MaybeUninit<ReplyWord>], ResponseHeader>;
pub type BoxError = Box<dyn std::error::Error>;

/// What the loop does after a request.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Continue,
    Close,
}

/// The regions of one reply buffer, as slices.
struct Regions<'a> {
    frames: &'a mut [u8],
    records: &'a mut [EnvRecord],
    final_frames: &'a mut [u8],
    final_records: &'a mut [EnvRecord],
    flags: &'a mut [u8],
}

/// Per-env bookkeeping of the autoreset modes, and reusable command buffers.
pub struct StepState {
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
    pub fn new(layout: ReplyLayout) -> Self {
        let n = layout.num_envs;
        Self {
            layout,
            commands: vec![EnvCommand::Keep; n],
            second: vec![EnvCommand::Keep; n],
            flags: vec![0; n],
            pending_reset: vec![false; n],
            last_reply: None,
        }
    }

    /// Environment `env` was restored from a snapshot: under NEXT_STEP it resets at its next
    /// step exactly when the snapshot was taken right after its episode ended.
    pub fn restored(&mut self, env: usize, episode_ended: bool) {
        self.pending_reset[env] = episode_ended;
    }

    /// Answers one step request (errors are those of loaning or sending the reply).
    pub fn handle(
        &mut self,
        env: &mut BatchEnv,
        active: &StepRequest,
    ) -> Result<Outcome, BoxError> {
        let header = *active.user_header();
        let mut reply = active.loan_slice_uninit(self.layout.words())?;
        *reply.user_header_mut() = ResponseHeader {
            sequence: header.sequence,
            num_envs: self.layout.num_envs as u32,
            ..Default::default()
        };
        let outcome = match self.check(&header, active.payload().len()) {
            Err(why) => refuse(&mut reply, &why),
            Ok(CMD_CLOSE) => Outcome::Close,
            Ok(_) => match self.apply(env, header.autoreset_mode, active.payload(), &mut reply) {
                Ok(()) => Outcome::Continue,
                Err(why) => refuse(&mut reply, &why),
            },
        };
        // SAFETY: `assume_init` asserts that every ReplyWord holds a value. The buffer comes from
        // the server's own pool, whose pages are zero-filled when the segment is created and only
        // ever written with whole values by this process, so every word is an initialised u64
        // (any bit pattern is a valid u64), whether or not this request wrote it.
        unsafe { reply.assume_init() }.send()?;
        Ok(outcome)
    }

    /// The header's command, or why the request is refused.
    fn check(&self, header: &RequestHeader, slots: usize) -> Result<u32, String> {
        let n = self.layout.num_envs;
        if header.protocol_version != PROTOCOL_VERSION {
            return Err(format!("request of protocol version {} sent to a server of protocol version {PROTOCOL_VERSION}", header.protocol_version));
        }
        if header.num_envs as usize != n || slots != n {
            return Err(format!(
                "request for {} envs ({slots} slots) sent to a server of {n} envs",
                header.num_envs
            ));
        }
        match header.command {
            CMD_CLOSE => Ok(CMD_CLOSE),
            CMD_APPLY if header.autoreset_mode <= AUTORESET_DISABLED => Ok(CMD_APPLY),
            CMD_APPLY => Err(format!(
                "unknown autoreset mode {} (allowed: 0..={AUTORESET_DISABLED})",
                header.autoreset_mode
            )),
            other => Err(format!(
                "unknown command {other} (allowed: {CMD_APPLY} apply, {CMD_CLOSE} close)"
            )),
        }
    }

    /// The env commands of the slots, or why they are refused (nothing changed yet).
    fn decode(&mut self, mode: u32, slots: &[EnvCommandSlot]) -> Result<bool, String> {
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
                other => return Err(format!("actions[{i}]: unknown op {other} (allowed: {OP_KEEP} keep, {OP_STEP} step, {OP_RESET} reset)")),
            };
        }
        Ok(any_keep)
    }

    /// Runs a checked request into the reply buffer.
    fn apply(
        &mut self,
        env: &mut BatchEnv,
        mode: u32,
        slots: &[EnvCommandSlot],
        reply: &mut ReplyBuffer,
    ) -> Result<(), String> {
        let any_keep = self.decode(mode, slots)?;
        let base = reply.payload_mut().as_mut_ptr() as *mut u8;
        // SAFETY: `base` is the start of this request's reply payload: `layout.words()` ReplyWords,
        // i.e. `layout.total_bytes` bytes, loaned to this process alone until it is sent; nothing
        // else touches `reply` while the slices in `out` live (they end with this function). That
        // is what `regions` requires.
        let out = unsafe { regions(&self.layout, base) };
        env.apply(&self.commands, out.frames, out.records)
            .map_err(|e| e.to_string())?;
        if any_keep {
            self.copy_kept_envs(base, out.frames, out.records);
        }
        if self.finish_episodes(
            mode,
            &mut *out.frames,
            &mut *out.records,
            out.final_frames,
            out.final_records,
        ) {
            env.apply(&self.second, out.frames, out.records)
                .map_err(|e| e.to_string())?;
        }
        out.flags.copy_from_slice(&self.flags);
        self.last_reply = Some(base as *const u8);
        Ok(())
    }

    /// A kept env shows what the last reply showed: copy it across from that buffer (when the
    /// pool handed out the same buffer again, there is nothing to do).
    fn copy_kept_envs(&self, base: *mut u8, frames: &mut [u8], records: &mut [EnvRecord]) {
        let Some(prev) = self
            .last_reply
            .filter(|&p| !std::ptr::eq(p, base as *const u8))
        else {
            return;
        };
        let (l, fl) = (&self.layout, self.layout.frame_len);
        for (i, cmd) in self.commands.iter().enumerate() {
            if *cmd == EnvCommand::Keep {
                // SAFETY: `prev` is the start of an earlier reply buffer of the same pool, which
                // stays mapped for the server's lifetime and holds `layout.total_bytes` bytes;
                // only this process writes it and it is not being written now (the one buffer in
                // use is `base`, a different one), so reading env i's frame and its record (an
                // 8-aligned, plain-old-data EnvRecord) from it races with nothing.
                unsafe {
                    std::ptr::copy_nonoverlapping(
                        prev.add(l.frames_offset + i * fl),
                        frames.as_mut_ptr().add(i * fl),
                        fl,
                    );
                    records[i] = *(prev.add(l.records_offset) as *const EnvRecord).add(i);
                }
            }
        }
    }

    /// Autoreset bookkeeping after the step; returns whether envs must be reset in this request
    /// (SAME_STEP: their last frame and record are kept in the final regions first).
    fn finish_episodes(
        &mut self,
        mode: u32,
        frames: &mut [u8],
        records: &mut [EnvRecord],
        final_frames: &mut [u8],
        final_records: &mut [EnvRecord],
    ) -> bool {
        let fl = self.layout.frame_len;
        let mut any_final = false;
        for i in 0..self.layout.num_envs {
            let stepped = matches!(self.commands[i], EnvCommand::Step { .. });
            let done = stepped && (records[i].terminated != 0 || records[i].truncated != 0);
            self.second[i] = EnvCommand::Keep;
            match self.commands[i] {
                EnvCommand::Reset { .. } => self.pending_reset[i] = false,
                EnvCommand::Step { .. } if mode == AUTORESET_NEXT_STEP => {
                    self.pending_reset[i] = done
                }
                EnvCommand::Step { .. } if mode == AUTORESET_SAME_STEP && done => {
                    final_frames[i * fl..(i + 1) * fl]
                        .copy_from_slice(&frames[i * fl..(i + 1) * fl]);
                    final_records[i] = records[i];
                    self.flags[i] |= FLAG_FINAL;
                    self.second[i] = EnvCommand::Reset { seed: None };
                    any_final = true;
                }
                _ => {}
            }
        }
        any_final
    }
}

/// Marks a reply as a refusal with its reason.
fn refuse(reply: &mut ReplyBuffer, why: &str) -> Outcome {
    reply.user_header_mut().status = STATUS_ERROR;
    reply.user_header_mut().set_message(why);
    Outcome::Continue
}

/// The regions of the reply buffer starting at `base`.
///
/// # Safety
/// `base` must point to a reply buffer of `layout.total_bytes` bytes that the caller may write
/// exclusively while the slices live. Then this is sound: the buffer always holds values (its
/// pages are zero-filled at creation and only ever written with whole values), so viewing it as
/// bytes, and as `EnvRecord`s (plain old data of integers and floats: every bit pattern is
/// valid), reads nothing uninitialised; the five regions are disjoint (`ReplyLayout::new` lays
/// them out one after the other); and each is 8-byte aligned as EnvRecord needs (the buffer is a
/// `[ReplyWord]`, 8-aligned, and every offset is a multiple of `REGION_ALIGN`).
unsafe fn regions<'a>(layout: &ReplyLayout, base: *mut u8) -> Regions<'a> {
    let (n, fl) = (layout.num_envs, layout.frame_len);
    // SAFETY: the caller's contract above.
    unsafe {
        Regions {
            frames: std::slice::from_raw_parts_mut(base.add(layout.frames_offset), n * fl),
            records: std::slice::from_raw_parts_mut(
                base.add(layout.records_offset) as *mut EnvRecord,
                n,
            ),
            final_frames: std::slice::from_raw_parts_mut(
                base.add(layout.final_frames_offset),
                n * fl,
            ),
            final_records: std::slice::from_raw_parts_mut(
                base.add(layout.final_records_offset) as *mut EnvRecord,
                n,
            ),
            flags: std::slice::from_raw_parts_mut(base.add(layout.flags_offset), n),
        }
    }
}
