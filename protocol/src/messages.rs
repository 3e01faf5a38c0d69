//! Shared-memory layouts of the iceoryx2 services between `sim-server serve` and its clients.
//!
//! Every layout is `#[repr(C)]`, defined here once, and carries an explicit iceoryx2 type name
//! with the protocol version in it, so that a client of another version cannot open the data
//! service by accident. Python mirrors these structs with `ctypes` (`linefollow/_protocol.py`)
//! and checks their sizes against the layout description of the handshake.
//!
//! Services of one server instance named `NAME` (see [`ServiceNames`]):
//! - `linefollow/NAME/hello`: request-response of raw bytes (`[u8]` both ways, version-agnostic):
//!   the client sends a JSON [`HELLO`-document](crate::messages#handshake), the server answers with
//!   its version, the effective config, N and the reply layout, or with an error naming both versions.
//! - `linefollow/NAME/v{PROTOCOL_VERSION}/step`: request-response, request = [`RequestHeader`] + `[EnvCommandSlot; N]`,
//!   response = [`ResponseHeader`] + `[ReplyWord]` holding the reply buffer described by [`ReplyLayout`].
//! - `linefollow/NAME/v{PROTOCOL_VERSION}/state`: request-response of bytes with [`StateRequestHeader`] /
//!   [`ResponseHeader`]: state snapshots ([`CMD_GET_STATE`], [`CMD_SET_STATE`]). Both payloads are
//!   `[StateEntry; count]` followed by the entries' blobs, end to end; a blob is opaque to the client.
//! - `linefollow/NAME/to_server` and `.../to_client`: events that wake the blocked side (no payload, so version-agnostic like `hello`).
//!
//! # Handshake
//! Client → server: `{"protocol_version": 2, "client_pid": 1234, "client": "linefollow 0.1.0"}`.
//! Server → client: `{"ok": true, "protocol_version": 2, "server_pid": ..., "num_envs": N,
//! "config": {EnvConfig}, "layout": {ReplyLayout}, "services": {...}, "sizes": {...}}`
//! or `{"ok": false, "protocol_version": 2, "error": "..."}`.

use crate::record::EnvRecord;
use crate::PROTOCOL_VERSION;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Alignment of every region inside the reply buffer (a cache line).
pub const REGION_ALIGN: usize = 64;

/// `RequestHeader::command`: apply the per-env commands of the payload.
pub const CMD_APPLY: u32 = 1;
/// `RequestHeader::command`: the server answers, then exits.
pub const CMD_CLOSE: u32 = 2;

/// `StateRequestHeader::command`: answer with the snapshot of every env the entries name
/// (the request's entries have `len` 0; the reply's say each blob's length).
pub const CMD_GET_STATE: u32 = 3;
/// `StateRequestHeader::command`: restore each named env from its blob. Every blob is checked
/// before any env changes: one bad blob refuses the whole request.
pub const CMD_SET_STATE: u32 = 4;

/// `EnvCommandSlot::op`: leave the env as it is (its frame and record are those of the last reply).
pub const OP_KEEP: u8 = 0;
/// `EnvCommandSlot::op`: step with `omega` (and `v` when `use_v` is 1).
pub const OP_STEP: u8 = 1;
/// `EnvCommandSlot::op`: reset, reseeding with `seed` when `has_seed` is 1.
pub const OP_RESET: u8 = 2;

/// `RequestHeader::autoreset_mode` (Gymnasium's `AutoresetMode`).
pub const AUTORESET_NEXT_STEP: u32 = 0;
pub const AUTORESET_SAME_STEP: u32 = 1;
pub const AUTORESET_DISABLED: u32 = 2;

/// `ResponseHeader::status`.
pub const STATUS_OK: u32 = 0;
/// The request was refused; nothing changed; `ResponseHeader::message` says why.
pub const STATUS_ERROR: u32 = 1;

/// Bits of the per-env flag byte of the reply.
/// The env ended an episode in this step and was reset (SAME_STEP): its final frame and record
/// are in the final regions.
pub const FLAG_FINAL: u8 = 1;
/// The env was reset in this request instead of stepping (NEXT_STEP autoreset, or an explicit reset).
pub const FLAG_RESET: u8 = 2;

pub const MESSAGE_LEN: usize = 240;

/// Event id the client uses to say "a step request is waiting" / the server "a response is waiting".
pub const EVENT_DATA: usize = 1;
/// Event id of a handshake request or response.
pub const EVENT_HELLO: usize = 2;
/// Event id of a state (snapshot) request or response.
pub const EVENT_STATE: usize = 3;
/// Sent by iceoryx2 when a notifier's process died and its node was cleaned up.
pub const EVENT_NOTIFIER_DEAD: usize = 6;
/// Sent by iceoryx2 when a notifier was dropped cleanly.
pub const EVENT_NOTIFIER_DROPPED: usize = 7;
/// Largest event id either side sends.
pub const EVENT_ID_MAX: usize = 8;

/// Where one user's iceoryx2 files live. iceoryx2's default root (`/tmp/iceoryx2`, mode 0750)
/// belongs to whoever created it first and locks every other user out, and its default file
/// prefix is shared by every user's files in `/dev/shm`: so each user gets a root directory and
/// a file prefix of their own, derived from the (effective) uid on both sides.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct IpcNamespace {
    /// Directory of iceoryx2's node and service records (with a trailing `/`).
    pub root_path: String,
    /// Prefix of every file iceoryx2 creates (in `/dev/shm` and under `root_path`).
    pub prefix: String,
}

impl IpcNamespace {
    pub fn for_uid(uid: u32) -> Self {
        Self {
            root_path: format!("/tmp/iceoryx2-linefollow-{uid}/"),
            prefix: format!("iox2_lf{uid}_"),
        }
    }
}

/// The fixed header of every step request.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("linefollow_request_header_v7")]
pub struct RequestHeader {
    pub protocol_version: u32,
    /// [`CMD_APPLY`] or [`CMD_CLOSE`].
    pub command: u32,
    /// One of the `AUTORESET_*` modes.
    pub autoreset_mode: u32,
    /// Number of command slots in the payload (must equal the server's N).
    pub num_envs: u32,
    /// Echoed in the response.
    pub sequence: u64,
}

/// One environment's command in a step request.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("linefollow_env_command_v7")]
pub struct EnvCommandSlot {
    /// Angular velocity (rad/s).
    pub omega: f64,
    /// Forward speed (m/s), used when `use_v` is 1; otherwise the config's `v0`.
    pub v: f64,
    /// Seed of a reset, used when `has_seed` is 1.
    pub seed: u64,
    /// The camera pan angle to move to (rad, left positive), used when `use_pan` is 1; otherwise
    /// the pan joint holds its angle.
    pub pan: f64,
    /// [`OP_KEEP`], [`OP_STEP`] or [`OP_RESET`].
    pub op: u8,
    pub has_seed: u8,
    pub use_v: u8,
    pub use_pan: u8,
    pub _pad: [u8; 4],
}

/// The fixed header of every state request (the response has a [`ResponseHeader`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("linefollow_state_request_header_v7")]
pub struct StateRequestHeader {
    pub protocol_version: u32,
    /// [`CMD_GET_STATE`] or [`CMD_SET_STATE`].
    pub command: u32,
    /// The server's N (checked, like a step request's).
    pub num_envs: u32,
    /// Number of [`StateEntry`]s at the start of the payload.
    pub count: u32,
    /// Echoed in the response.
    pub sequence: u64,
}

/// One env's entry in a state request or response: which env, and the length of its blob.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StateEntry {
    pub env: u32,
    pub len: u32,
}

impl StateEntry {
    pub const SIZE: usize = std::mem::size_of::<StateEntry>();

    /// The entries at the start of a state payload and the bytes after them, or why not.
    pub fn split(payload: &[u8], count: usize) -> Result<(Vec<StateEntry>, &[u8]), String> {
        let table = count
            .checked_mul(Self::SIZE)
            .filter(|&t| t <= payload.len())
            .ok_or_else(|| {
                format!(
                    "the payload ({} bytes) is too short for {count} entries of {} bytes",
                    payload.len(),
                    Self::SIZE
                )
            })?;
        let word = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        let entries = payload[..table]
            .chunks_exact(Self::SIZE)
            .map(|c| StateEntry {
                env: word(&c[..4]),
                len: word(&c[4..]),
            })
            .collect();
        Ok((entries, &payload[table..]))
    }

    /// Appends the entry as the client's numpy dtype reads it (little endian).
    pub fn write(&self, out: &mut Vec<u8>) {
        out.extend(self.env.to_le_bytes());
        out.extend(self.len.to_le_bytes());
    }
}

/// The fixed header of every step response.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("linefollow_response_header_v7")]
pub struct ResponseHeader {
    pub protocol_version: u32,
    /// [`STATUS_OK`] or [`STATUS_ERROR`].
    pub status: u32,
    /// The request's sequence number.
    pub sequence: u64,
    pub num_envs: u32,
    /// Length of the UTF-8 text in `message`.
    pub message_len: u32,
    pub message: [u8; MESSAGE_LEN],
}

impl Default for ResponseHeader {
    fn default() -> Self {
        Self {
            protocol_version: PROTOCOL_VERSION,
            status: STATUS_OK,
            sequence: 0,
            num_envs: 0,
            message_len: 0,
            message: [0; MESSAGE_LEN],
        }
    }
}

impl ResponseHeader {
    /// Stores `text`, cut at a character boundary to fit.
    pub fn set_message(&mut self, text: &str) {
        let mut end = text.len().min(MESSAGE_LEN);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        self.message[..end].copy_from_slice(&text.as_bytes()[..end]);
        self.message_len = end as u32;
    }

    pub fn message(&self) -> &str {
        std::str::from_utf8(&self.message[..self.message_len as usize]).unwrap_or("<invalid utf-8>")
    }
}

/// The element of the reply slice: 8 bytes, so the reply buffer is 8-byte aligned for the records.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("linefollow_reply_word_v7")]
pub struct ReplyWord {
    pub bits: u64,
}

/// Where each region lies in the reply buffer (byte offsets from its start, each a multiple of
/// [`REGION_ALIGN`]). Sent in the handshake; the client builds its numpy views from it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplyLayout {
    pub num_envs: usize,
    pub width: usize,
    pub height: usize,
    /// `width * height`: frame i is `frames[i*frame_len .. (i+1)*frame_len]`, u8 row-major.
    pub frame_len: usize,
    pub record_size: usize,
    /// `u8[N][H][W]`: the frames after this request.
    pub frames_offset: usize,
    /// `EnvRecord[N]`: the records after this request.
    pub records_offset: usize,
    /// `u8[N][H][W]`: the last frame of the episodes that ended in this step (SAME_STEP), where flagged.
    pub final_frames_offset: usize,
    /// `EnvRecord[N]`: their last record.
    pub final_records_offset: usize,
    /// `u8[N]`: `FLAG_*` bits per env.
    pub flags_offset: usize,
    /// Total bytes (a multiple of 8).
    pub total_bytes: usize,
}

fn align_up(x: usize, a: usize) -> usize {
    x.div_ceil(a) * a
}

impl ReplyLayout {
    pub fn new(num_envs: usize, width: usize, height: usize) -> Self {
        let frame_len = width * height;
        let record_size = EnvRecord::SIZE;
        let frames_offset = 0;
        let records_offset = align_up(frames_offset + num_envs * frame_len, REGION_ALIGN);
        let final_frames_offset = align_up(records_offset + num_envs * record_size, REGION_ALIGN);
        let final_records_offset =
            align_up(final_frames_offset + num_envs * frame_len, REGION_ALIGN);
        let flags_offset = align_up(final_records_offset + num_envs * record_size, REGION_ALIGN);
        let total_bytes = align_up(flags_offset + num_envs, REGION_ALIGN);
        Self {
            num_envs,
            width,
            height,
            frame_len,
            record_size,
            frames_offset,
            records_offset,
            final_frames_offset,
            final_records_offset,
            flags_offset,
            total_bytes,
        }
    }

    /// Length of the reply slice in [`ReplyWord`]s.
    pub fn words(&self) -> usize {
        self.total_bytes / std::mem::size_of::<ReplyWord>()
    }
}

/// The names of one server instance's services.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ServiceNames {
    pub hello: String,
    pub step: String,
    pub state: String,
    pub to_server: String,
    pub to_client: String,
    pub server_node: String,
    /// Every client's node name starts with this (then its pid).
    pub client_node_prefix: String,
}

impl ServiceNames {
    pub fn new(name: &str) -> Self {
        let v = PROTOCOL_VERSION;
        Self {
            hello: format!("linefollow/{name}/hello"),
            step: format!("linefollow/{name}/v{v}/step"),
            state: format!("linefollow/{name}/v{v}/state"),
            to_server: format!("linefollow/{name}/to_server"),
            to_client: format!("linefollow/{name}/to_client"),
            server_node: format!("linefollow-server/{name}"),
            client_node_prefix: format!("linefollow-client/{name}/"),
        }
    }
}

/// Field names, offsets and numpy type codes of [`EnvRecord`], for the handshake (derived from
/// the record's one field list, [`EnvRecord::fields`]).
pub fn record_fields() -> Vec<(String, usize, &'static str)> {
    EnvRecord::fields()
}

/// Field names, offsets and numpy type codes of [`EnvCommandSlot`], for the handshake
/// (the client builds the numpy dtype of its command slots from it).
pub fn command_fields() -> Vec<(&'static str, usize, &'static str)> {
    use std::mem::offset_of;
    vec![
        ("omega", offset_of!(EnvCommandSlot, omega), "<f8"),
        ("v", offset_of!(EnvCommandSlot, v), "<f8"),
        ("seed", offset_of!(EnvCommandSlot, seed), "<u8"),
        ("pan", offset_of!(EnvCommandSlot, pan), "<f8"),
        ("op", offset_of!(EnvCommandSlot, op), "u1"),
        ("has_seed", offset_of!(EnvCommandSlot, has_seed), "u1"),
        ("use_v", offset_of!(EnvCommandSlot, use_v), "u1"),
        ("use_pan", offset_of!(EnvCommandSlot, use_pan), "u1"),
    ]
}

/// Field names, offsets and numpy type codes of [`StateEntry`], for the handshake.
pub fn state_entry_fields() -> Vec<(&'static str, usize, &'static str)> {
    use std::mem::offset_of;
    vec![
        ("env", offset_of!(StateEntry, env), "<u4"),
        ("len", offset_of!(StateEntry, len), "<u4"),
    ]
}

/// Sizes of the fixed structs, so the client can check its ctypes mirrors.
pub fn struct_sizes() -> serde_json::Value {
    serde_json::json!({
        "request_header": std::mem::size_of::<RequestHeader>(),
        "env_command": std::mem::size_of::<EnvCommandSlot>(),
        "response_header": std::mem::size_of::<ResponseHeader>(),
        "reply_word": std::mem::size_of::<ReplyWord>(),
        "state_request_header": std::mem::size_of::<StateRequestHeader>(),
        "state_entry": StateEntry::SIZE,
        "env_record": EnvRecord::SIZE,
    })
}

/// Every wire constant by name, sent in the handshake so a client checks its mirror of them
/// against the server's (the Python side keeps ctypes mirrors of these layouts).
pub fn wire_constants() -> serde_json::Value {
    serde_json::json!({
        "CMD_APPLY": CMD_APPLY, "CMD_CLOSE": CMD_CLOSE, "CMD_GET_STATE": CMD_GET_STATE, "CMD_SET_STATE": CMD_SET_STATE,
        "OP_KEEP": OP_KEEP, "OP_STEP": OP_STEP, "OP_RESET": OP_RESET,
        "AUTORESET_NEXT_STEP": AUTORESET_NEXT_STEP, "AUTORESET_SAME_STEP": AUTORESET_SAME_STEP, "AUTORESET_DISABLED": AUTORESET_DISABLED,
        "STATUS_OK": STATUS_OK, "STATUS_ERROR": STATUS_ERROR,
        "FLAG_FINAL": FLAG_FINAL, "FLAG_RESET": FLAG_RESET,
        "MESSAGE_LEN": MESSAGE_LEN,
        "EVENT_DATA": EVENT_DATA, "EVENT_HELLO": EVENT_HELLO, "EVENT_STATE": EVENT_STATE,
        "EVENT_NOTIFIER_DEAD": EVENT_NOTIFIER_DEAD, "EVENT_NOTIFIER_DROPPED": EVENT_NOTIFIER_DROPPED,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::ZeroCopySend;

    #[test]
    fn layouts_are_fixed_and_named_with_the_version() {
        assert_eq!(std::mem::size_of::<RequestHeader>(), 24);
        assert_eq!(std::mem::size_of::<EnvCommandSlot>(), 40);
        assert_eq!(std::mem::size_of::<ResponseHeader>(), 24 + MESSAGE_LEN);
        assert_eq!(std::mem::align_of::<ResponseHeader>(), 8);
        // SAFETY: `type_name` only returns the name set with `#[type_name]`; iceoryx2 marks it
        // unsafe because a wrong name breaks type matching, which this test checks.
        for name in unsafe {
            [
                RequestHeader::type_name(),
                EnvCommandSlot::type_name(),
                ResponseHeader::type_name(),
                ReplyWord::type_name(),
                StateRequestHeader::type_name(),
            ]
        } {
            assert!(name.ends_with(&format!("_v{PROTOCOL_VERSION}")), "{name}");
        }
    }

    #[test]
    fn reply_regions_are_aligned_and_disjoint() {
        for (n, w, h) in [(1, 80, 60), (3, 33, 17), (256, 320, 240)] {
            let l = ReplyLayout::new(n, w, h);
            let regions = [
                (l.frames_offset, n * l.frame_len),
                (l.records_offset, n * l.record_size),
                (l.final_frames_offset, n * l.frame_len),
                (l.final_records_offset, n * l.record_size),
                (l.flags_offset, n),
            ];
            for pair in regions.windows(2) {
                assert!(pair[0].0 + pair[0].1 <= pair[1].0);
            }
            for (off, _) in regions {
                assert_eq!(off % REGION_ALIGN, 0);
            }
            assert!(l.flags_offset + n <= l.total_bytes && l.total_bytes.is_multiple_of(8));
        }
    }

    #[test]
    fn command_fields_cover_the_slot_without_overlap() {
        let size = std::mem::size_of::<EnvCommandSlot>();
        let width = |code: &str| if code.ends_with('8') { 8 } else { 1 };
        let mut spans: Vec<(usize, usize)> = command_fields()
            .iter()
            .map(|(_, off, code)| (*off, off + width(code)))
            .collect();
        spans.sort();
        assert!(spans.windows(2).all(|w| w[0].1 <= w[1].0), "{spans:?}");
        assert!(spans.last().unwrap().1 <= size);
        assert_eq!(command_fields().len(), 8);
    }

    #[test]
    fn state_entries_round_trip_and_a_short_table_is_refused() {
        let mut payload = vec![];
        StateEntry { env: 3, len: 2 }.write(&mut payload);
        payload.extend([7, 8]);
        let (entries, rest) = StateEntry::split(&payload, 1).unwrap();
        assert_eq!(
            (entries, rest),
            (vec![StateEntry { env: 3, len: 2 }], &[7u8, 8][..])
        );
        assert!(StateEntry::split(&payload, 2)
            .unwrap_err()
            .contains("too short for 2 entries"));
        assert!(
            StateEntry::split(&payload, usize::MAX).is_err(),
            "an overflowing count is refused, not a panic"
        );
    }

    #[test]
    fn each_user_gets_their_own_namespace() {
        let (a, b) = (IpcNamespace::for_uid(1000), IpcNamespace::for_uid(1001));
        assert_ne!(a.root_path, b.root_path);
        assert_ne!(a.prefix, b.prefix);
        assert!(a.root_path.ends_with('/') && a.root_path.contains("1000"));
        // Neither prefix is the start of the other's, so one user's files are never counted as another's.
        assert!(!IpcNamespace::for_uid(1)
            .prefix
            .starts_with(&IpcNamespace::for_uid(10).prefix));
        assert!(!IpcNamespace::for_uid(10)
            .prefix
            .starts_with(&IpcNamespace::for_uid(1).prefix));
    }

    #[test]
    fn response_message_is_cut_at_a_char_boundary() {
        let mut h = ResponseHeader::default();
        h.set_message(&"é".repeat(200));
        assert!(h.message_len as usize <= MESSAGE_LEN);
        assert!(h.message().chars().all(|c| c == 'é'));
    }
}
