//! State snapshots: the whole state of one environment as an opaque, versioned byte string.
//!
//! A blob is a fixed-size [`BlobHeader`] (magic, snapshot format version, protocol version, the
//! body's length and CRC-32) followed by the body, both encoded with bincode 2: the context the
//! state belongs to (the effective configuration and the reference law as built, as JSON), the
//! environment's `SimState` (pose, RNG, counters, episode draws, latency queue) and the reference
//! law's memory. A blob is only restored into an environment of the same context: another
//! resolution, track or law is refused, naming what differs; a truncated, corrupt or foreign blob
//! is refused before anything changes.

use crate::env::SimState;
use bincode::{Decode, Encode};
use protocol::{EnvConfig, PROTOCOL_VERSION};

/// The first bytes of every blob.
pub const MAGIC: [u8; 8] = *b"LFSNAP\0\x01";
/// Version of the blob's layout; bump it when `SimState` or the body change.
pub const SNAPSHOT_FORMAT: u32 = 2;
/// No blob is larger (a garbage length field must not make the decoder allocate gigabytes).
const MAX_BLOB: usize = 1 << 20;

#[derive(Debug, PartialEq, Encode, Decode)]
struct BlobHeader {
    magic: [u8; 8],
    format: u32,
    protocol: u32,
    body_len: u32,
    body_crc: u32,
}

/// bincode's fixed-width integers keep the header's size independent of its values.
const HEADER_LEN: usize = 8 + 4 * 4;

#[derive(Debug, PartialEq, Encode, Decode)]
struct Body {
    context: String,
    state: SimState,
    law_memory: Option<Vec<u8>>,
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard()
        .with_fixed_int_encoding()
        .with_limit::<MAX_BLOB>()
}

/// What a state belongs to: the effective configuration and the reference law's parameters.
pub fn context(config: &EnvConfig, reference: Option<serde_json::Value>) -> String {
    serde_json::json!({ "config": config, "reference_law": reference }).to_string()
}

/// The blob of one environment's state.
pub(crate) fn encode(context: &str, state: &SimState, law_memory: Option<Vec<u8>>) -> Vec<u8> {
    let body = bincode::encode_to_vec(
        Body {
            context: context.to_owned(),
            state: state.clone(),
            law_memory,
        },
        config(),
    )
    .expect("a state always encodes");
    let header = BlobHeader {
        magic: MAGIC,
        format: SNAPSHOT_FORMAT,
        protocol: PROTOCOL_VERSION,
        body_len: body.len() as u32,
        body_crc: crc32fast::hash(&body),
    };
    let mut blob = bincode::encode_to_vec(header, config()).expect("the header always encodes");
    debug_assert_eq!(blob.len(), HEADER_LEN);
    blob.extend(body);
    blob
}

/// The state and law memory of a blob taken in `context`, or why it cannot be restored here.
pub(crate) fn decode(blob: &[u8], context: &str) -> Result<(SimState, Option<Vec<u8>>), String> {
    if blob.len() < HEADER_LEN || blob[..MAGIC.len()] != MAGIC {
        return Err(
            if blob.len() >= MAGIC.len() && blob[..MAGIC.len()] == MAGIC {
                format!(
                    "it is truncated: {} bytes, shorter than the {HEADER_LEN}-byte header",
                    blob.len()
                )
            } else {
                format!("it is not a linefollow state snapshot ({} bytes that do not start with the snapshot magic)", blob.len())
            },
        );
    }
    let (header, _): (BlobHeader, usize) =
        bincode::decode_from_slice(&blob[..HEADER_LEN], config())
            .map_err(|e| format!("its header does not decode: {e}"))?;
    if header.format != SNAPSHOT_FORMAT {
        return Err(format!(
            "it has snapshot format version {}, this server reads version {SNAPSHOT_FORMAT}",
            header.format
        ));
    }
    if header.protocol != PROTOCOL_VERSION {
        return Err(format!("it was taken by a server of protocol version {}, this server speaks protocol version {PROTOCOL_VERSION}", header.protocol));
    }
    let body = &blob[HEADER_LEN..];
    if body.len() != header.body_len as usize {
        let how = if body.len() < header.body_len as usize {
            "truncated"
        } else {
            "too long"
        };
        return Err(format!(
            "it is {how}: its body has {} bytes, its header says {}",
            body.len(),
            header.body_len
        ));
    }
    if crc32fast::hash(body) != header.body_crc {
        return Err("it is corrupt: its checksum does not match its contents".into());
    }
    let (decoded, used): (Body, usize) =
        bincode::decode_from_slice(body, config()).map_err(|e| format!("it is corrupt: {e}"))?;
    if used != body.len() {
        return Err(format!(
            "it is corrupt: {} bytes after its end",
            body.len() - used
        ));
    }
    if decoded.context != context {
        return Err(format!(
            "it was taken with another configuration: {}",
            differences(&decoded.context, context)
        ));
    }
    Ok((decoded.state, decoded.law_memory))
}

/// The leaves that differ between two contexts, as `path: A in the snapshot, B here`.
fn differences(snapshot: &str, here: &str) -> String {
    let parse =
        |t: &str| serde_json::from_str::<serde_json::Value>(t).unwrap_or(serde_json::Value::Null);
    let mut found = Vec::new();
    collect_differences(&parse(snapshot), &parse(here), "", &mut found);
    if found.is_empty() {
        return "their descriptions differ".into();
    }
    let more = found.len().saturating_sub(4);
    found.truncate(4);
    let mut text = found.join("; ");
    if more > 0 {
        text += &format!("; and {more} more");
    }
    text
}

fn collect_differences(
    a: &serde_json::Value,
    b: &serde_json::Value,
    path: &str,
    out: &mut Vec<String>,
) {
    use serde_json::Value::Object;
    match (a, b) {
        (Object(x), Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for key in keys {
                let here = if path.is_empty() {
                    key.clone()
                } else {
                    format!("{path}.{key}")
                };
                let null = serde_json::Value::Null;
                collect_differences(
                    x.get(key).unwrap_or(&null),
                    y.get(key).unwrap_or(&null),
                    &here,
                    out,
                );
            }
        }
        (serde_json::Value::Array(x), serde_json::Value::Array(y)) if x.len() == y.len() => {
            for (i, (x, y)) in x.iter().zip(y).enumerate() {
                collect_differences(x, y, &format!("{path}[{i}]"), out);
            }
        }
        _ if a != b => {
            // The top level is {config, reference_law}: name config fields by their own path.
            let name = path.strip_prefix("config.").unwrap_or(path);
            out.push(format!("{name} is {a} in the snapshot, {b} here"));
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_name_the_dotted_fields() {
        let a = context(&EnvConfig::default(), None);
        let mut cfg = EnvConfig::default();
        cfg.camera.width = 80;
        cfg.dt = 0.02;
        let text = differences(&a, &context(&cfg, None));
        assert!(
            text.contains("camera.width is 320 in the snapshot, 80 here"),
            "{text}"
        );
        assert!(
            text.contains("dt is 0.04 in the snapshot, 0.02 here"),
            "{text}"
        );
        let law = differences(
            &a,
            &context(
                &EnvConfig::default(),
                Some(serde_json::json!({"controller": "kz"})),
            ),
        );
        assert!(
            law.contains("reference_law is null in the snapshot"),
            "{law}"
        );
    }

    #[test]
    fn garbage_and_short_blobs_are_refused_with_a_reason() {
        assert!(decode(b"", "c")
            .unwrap_err()
            .contains("not a linefollow state snapshot"));
        assert!(decode(&[0xff; 100], "c")
            .unwrap_err()
            .contains("not a linefollow state snapshot"));
        assert!(decode(&MAGIC, "c").unwrap_err().contains("truncated"));
    }
}
