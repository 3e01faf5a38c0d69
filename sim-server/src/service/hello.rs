//! The handshake: the JSON document that tells a client everything about this server.

use crate::env::BatchEnv;
use protocol::messages::*;
use protocol::PROTOCOL_VERSION;

/// Room for a handshake document (bytes); a longer one (a long track list) gets what it needs.
pub const HELLO_MAX_BYTES: usize = 1 << 16;

/// The document a well-formed handshake is answered with.
pub fn document(
    env: &BatchEnv,
    layout: &ReplyLayout,
    names: &ServiceNames,
    namespace: &IpcNamespace,
    max_borrowed: usize,
) -> serde_json::Value {
    // Env 0's track's centre line for the client's top view, from the one track model (≤ 1000
    // points, 0.1 mm); none when env 0's track is drawn per episode.
    let tracks = &env.world().tracks;
    let first = tracks[0].fixed();
    let centre_line: Vec<[f64; 2]> = first.map_or_else(Vec::new, |track| {
        track
            .sample_centre_line((track.length() / 1000.0).max(0.02))
            .iter()
            .map(|p| [(p.x * 1e4).round() / 1e4, (p.y * 1e4).round() / 1e4])
            .collect()
    });
    // Every entry of the track list: env i runs entry i % len.
    let entries: Vec<serde_json::Value> = env
        .config()
        .track
        .specs()
        .iter()
        .zip(tracks)
        .map(|(spec, t)| {
            serde_json::json!({
                "track": spec.to_string(),
                "per_episode": t.per_episode(),
                "length_m": t.fixed().map(|t| t.length()),
                "closed": t.fixed().is_none_or(|t| t.is_closed()),
            })
        })
        .collect();
    // The reference law's parameters as built (law, effective horizon, gain), or null without one.
    let reference = env.reference().map(|law| law.describe());
    serde_json::json!({
        "ok": true,
        "protocol_version": PROTOCOL_VERSION,
        "server": format!("sim-server {}", env!("CARGO_PKG_VERSION")),
        "server_pid": std::process::id(),
        "num_envs": env.num_envs(),
        "config": env.config(),
        "reference_k": reference.as_ref().and_then(|r| r.get("k")),
        "reference": reference,
        "track_length_m": first.map(|t| t.length()),
        "tracks": entries,
        "schema": protocol::EnvConfig::json_schema(),
        "layout": layout,
        "record_fields": record_fields(),
        "command_fields": command_fields(),
        "state_entry_fields": state_entry_fields(),
        "sizes": struct_sizes(),
        "constants": wire_constants(),
        "services": names,
        "namespace": namespace,
        "max_borrowed_replies": max_borrowed,
        "track_centre_line": centre_line,
        "track_closed": first.is_none_or(|t| t.is_closed()),
    })
}

/// The server's answer to a handshake request.
pub fn reply(doc: &serde_json::Value, request: &[u8]) -> String {
    let refuse = |msg: String| {
        serde_json::json!({"ok": false, "protocol_version": PROTOCOL_VERSION, "error": msg})
            .to_string()
    };
    let parsed: serde_json::Value = match std::str::from_utf8(request)
        .ok()
        .and_then(|t| serde_json::from_str(t).ok())
    {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn handshake_refuses_another_version_naming_both() {
        let doc = serde_json::json!({"ok": true, "protocol_version": PROTOCOL_VERSION});
        let ok: serde_json::Value = serde_json::from_str(&reply(
            &doc,
            format!(r#"{{"protocol_version": {PROTOCOL_VERSION}}}"#).as_bytes(),
        ))
        .unwrap();
        assert_eq!(ok["ok"], true);
        let other = PROTOCOL_VERSION + 1;
        let refused: serde_json::Value = serde_json::from_str(&reply(
            &doc,
            format!(r#"{{"protocol_version": {other}}}"#).as_bytes(),
        ))
        .unwrap();
        assert_eq!(refused["ok"], false);
        let msg = refused["error"].as_str().unwrap();
        assert!(
            msg.contains(&format!("protocol version {PROTOCOL_VERSION}"))
                && msg.contains(&format!("protocol version {other}")),
            "{msg}"
        );
        let garbage: serde_json::Value = serde_json::from_str(&reply(&doc, b"\xff")).unwrap();
        assert_eq!(garbage["ok"], false);
    }
}
