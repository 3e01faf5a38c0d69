//! One entry of the configured track list, ready for a batch: a track built once, or a random
//! track drawn anew for every episode from the environment's RNG.

use super::random::{self, RandomTrackParams};
use super::Track;
use protocol::{ConfigError, TrackSpec};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::sync::Arc;

/// Seeds drawn for one episode's random track before the batch falls back to its checked track.
const MAX_TRACK_DRAWS: usize = 16;

/// One entry of the configured track list, ready to run.
#[derive(Clone, Debug)]
pub enum BatchTrack {
    /// Built once; every episode runs it (`seed`: the seed of a `random:seed=K` track).
    Fixed {
        track: Arc<Track>,
        seed: Option<u64>,
    },
    /// A random track without a seed: each episode draws a seed from the env's RNG and builds
    /// the track of that seed. `checked` is the track of seed 0, built at start to check that the
    /// bounds give tracks at all; an episode runs it if [`MAX_TRACK_DRAWS`] seeds in a row give none.
    PerEpisode {
        params: RandomTrackParams,
        checked: Arc<Track>,
    },
}

impl BatchTrack {
    pub(crate) fn new(spec: &TrackSpec, base_dir: &Path) -> Result<BatchTrack, ConfigError> {
        Ok(match *spec {
            TrackSpec::Random {
                seed: None,
                min_radius,
                min_inflection_gap,
                length,
            } => {
                let params = RandomTrackParams {
                    seed: 0,
                    min_radius,
                    min_inflection_gap,
                    length,
                };
                BatchTrack::PerEpisode {
                    params,
                    checked: Arc::new(random::build(&params)?),
                }
            }
            TrackSpec::Random { seed, .. } => BatchTrack::Fixed {
                track: Arc::new(Track::from_spec(spec, base_dir)?),
                seed,
            },
            _ => BatchTrack::Fixed {
                track: Arc::new(Track::from_spec(spec, base_dir)?),
                seed: None,
            },
        })
    }

    /// The track an environment holds before its first reset.
    pub(crate) fn initial(&self) -> (Option<u64>, Arc<Track>) {
        match self {
            BatchTrack::Fixed { track, seed } => (*seed, track.clone()),
            BatchTrack::PerEpisode { params, checked } => (Some(params.seed), checked.clone()),
        }
    }

    /// The track of a new episode (a per-episode track draws its seed from `rng`).
    pub(crate) fn draw(&self, rng: &mut ChaCha8Rng) -> (Option<u64>, Arc<Track>) {
        match self {
            BatchTrack::Fixed { .. } => self.initial(),
            BatchTrack::PerEpisode { params, .. } => (0..MAX_TRACK_DRAWS)
                .find_map(|_| {
                    let seed = u64::from(rng.random::<u32>());
                    let track = random::build(&RandomTrackParams { seed, ..*params }).ok()?;
                    Some((Some(seed), Arc::new(track)))
                })
                .unwrap_or_else(|| self.initial()),
        }
    }

    /// The track of seed `seed` (a snapshot's), or why it cannot be had.
    pub(crate) fn rebuild(&self, seed: Option<u64>) -> Result<Arc<Track>, String> {
        match (self, seed) {
            (BatchTrack::Fixed { track, seed: own }, _) if *own == seed => Ok(track.clone()),
            (BatchTrack::PerEpisode { params, checked }, Some(seed)) => {
                if seed == params.seed {
                    return Ok(checked.clone());
                }
                random::build(&RandomTrackParams { seed, ..*params })
                    .map(Arc::new)
                    .map_err(|e| format!("its random track of seed {seed} does not build: {e}"))
            }
            _ => Err(format!(
                "its track seed {seed:?} does not fit this track entry ({})",
                match self {
                    BatchTrack::Fixed { seed, .. } => format!("a fixed track of seed {seed:?}"),
                    BatchTrack::PerEpisode { .. } => "a random track drawn per episode".into(),
                }
            )),
        }
    }

    /// Whether each episode draws its own track.
    pub fn per_episode(&self) -> bool {
        matches!(self, BatchTrack::PerEpisode { .. })
    }

    /// The fixed track (None for one drawn per episode).
    pub fn fixed(&self) -> Option<&Track> {
        match self {
            BatchTrack::Fixed { track, .. } => Some(track),
            BatchTrack::PerEpisode { .. } => None,
        }
    }
}
