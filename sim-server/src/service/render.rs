//! One picture request ([`CMD_RENDER`] on the state service): the env's picture from its own
//! state and the record and frame the client sends back (`crate::view`). Nothing changes.

use crate::env::BatchEnv;
use crate::view::{self, Framing, Shown};
use protocol::messages::*;
use protocol::EnvRecord;

/// The reply's payload (width, height, RGB rows), or why the request is refused.
pub fn answer(env: &BatchEnv, payload: &[u8]) -> Result<Vec<u8>, String> {
    let (request, rest) = RenderRequest::split(payload)?;
    let n = env.num_envs();
    let i = request.env as usize;
    if i >= n {
        return Err(format!(
            "render: env {} is outside the allowed range [0, {}]",
            request.env,
            n - 1
        ));
    }
    view::check_width(request.width).map_err(|e| e.to_string())?;
    let framing = match request.framing {
        FRAMING_FOLLOW => Framing::Follow,
        FRAMING_WHOLE_TRACK => Framing::WholeTrack,
        other => return Err(format!("render: unknown framing {other} (allowed: {FRAMING_FOLLOW} follow, {FRAMING_WHOLE_TRACK} whole track)")),
    };
    let want = EnvRecord::SIZE + env.frame_len();
    if rest.len() != want {
        return Err(format!(
            "render: the record and frame take {} bytes, the payload holds {}",
            want,
            rest.len()
        ));
    }
    let (record, frame) = rest.split_at(EnvRecord::SIZE);
    let record = EnvRecord::from_bytes(record).expect("the length was checked");
    let (index, track_seed) = env.track_of(i);
    let name = view::track_name(env.config(), index, track_seed);
    let shown = Shown {
        frame,
        record: &record,
        seed: (request.has_seed != 0).then_some(request.seed),
        track_name: &name,
    };
    let picture = view::draw(env.config(), &env.watch(i), &shown, request.width, framing)
        .map_err(|e| e.to_string())?;
    let mut out = Vec::with_capacity(8 + picture.rgb.len());
    out.extend(picture.width.to_le_bytes());
    out.extend(picture.height.to_le_bytes());
    out.extend(&picture.rgb);
    Ok(out)
}
