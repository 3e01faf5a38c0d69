//! The batched environment: N independent robots, stepped together on a thread pool. Each runs
//! its own track: entry `i % len` of the configured list, built once and shared, or, for a random
//! track without a seed, its own track drawn at every reset from the env's RNG.
//!
//! Each environment owns its state and its seeded RNG, and writes its frame and its
//! [`EnvRecord`] straight into the caller's buffers (shared memory, for the server): nothing is
//! copied. Environments never read each other's state, so the same seed gives bit-identical
//! frames and trajectories whatever the batch size and the number of threads.
//!
//! Reward, termination and truncation are defined in `protocol::config` (`RewardConfig`,
//! `TerminationConfig`, `EnvConfig::max_steps`); `terminated` and `truncated` are never folded together.

use crate::exact_perception::ExactPerception;
use crate::kinematics::{apply_wheel_limits, Pose};
use crate::metrics::EpisodeStats;
use crate::render::{RenderScratch, Renderer};
use crate::robot::{PendingAction, RobotState};
use crate::sensor::{standard_normal as normal, Lighting, SensorModel};
use crate::track::{BatchTrack, Projection, Track, Vec2};
use crate::world::EpisodeWorld;
use controllers::{Action, ControllerSpec, ExactView, Observation, Perception, Policy};
use protocol::config::RewardVersion;
use protocol::record::WorldDraws;
use protocol::{ConfigError, EnvConfig, EnvRecord, ResolvedWorld};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::fmt;
use std::path::Path;
use std::sync::Arc;

/// What to do with one environment in a batch call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EnvCommand {
    /// Advance one control period with angular velocity `omega` (rad/s), speed `v` (m/s, V0 if
    /// None) and the camera's pan joint moving towards `pan` (rad, left positive; None: hold it).
    Step {
        omega: f64,
        v: Option<f64>,
        pan: Option<f64>,
    },
    /// Start a new episode; `Some(seed)` reseeds the environment's RNG, `None` continues its stream.
    Reset { seed: Option<u64> },
    /// Leave the environment, its frame and its record untouched.
    Keep,
}

impl EnvCommand {
    /// The closed loop on the served reference law's ω: a reset where the record's episode
    /// ended, else a step at its `reference_omega` (speed V0, the pan held).
    pub fn follow_reference(r: &EnvRecord) -> EnvCommand {
        if r.terminated != 0 || r.truncated != 0 {
            EnvCommand::Reset { seed: None }
        } else {
            EnvCommand::Step {
                omega: r.reference_omega,
                v: None,
                pan: None,
            }
        }
    }
}

/// A bad command, reported before any environment is changed.
#[derive(Clone, Debug, PartialEq)]
pub struct StepError {
    pub field: String,
    pub message: String,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid `{}`: {}", self.field, self.message)
    }
}

impl std::error::Error for StepError {}

/// The geometry shared by all environments of a batch.
#[derive(Debug)]
pub struct World {
    pub config: EnvConfig,
    /// The configured tracks, in the order of `config.track`: env i runs entry `i % len`.
    pub tracks: Vec<BatchTrack>,
    pub renderer: Renderer,
    pub sensor: SensorModel,
    /// The randomization items in force (explicit items over the preset).
    pub randomization: ResolvedWorld,
    /// The reported world of an episode when nothing is randomized.
    clean_draws: WorldDraws,
    /// Where the true line is (every record's `z_exact`, an exact-perception law's input).
    pub exact: ExactPerception,
}

impl World {
    pub fn new(config: EnvConfig, base_dir: &Path) -> Result<World, ConfigError> {
        config.validate()?;
        // An entry named again shares the track built for its first mention.
        let mut first_of: std::collections::HashMap<String, usize> = Default::default();
        let mut tracks: Vec<BatchTrack> = Vec::with_capacity(config.track.specs().len());
        for (i, spec) in config.track.specs().iter().enumerate() {
            let name = spec.to_string();
            let built = match first_of.get(&name) {
                Some(&j) => tracks[j].clone(),
                None => {
                    BatchTrack::new(spec, base_dir).map_err(|e| config.track.name_entry(i, e))?
                }
            };
            first_of.entry(name).or_insert(i);
            tracks.push(built);
        }
        let renderer = Renderer::new(&config.camera, &config.line);
        let sensor = SensorModel::new(&config.sensor);
        let exact = ExactPerception::new(&config);
        let randomization = config.randomization.world();
        let clean_draws = WorldDraws::clean(&config);
        Ok(World {
            config,
            tracks,
            renderer,
            sensor,
            randomization,
            clean_draws,
            exact,
        })
    }

    /// The randomized world of one episode, drawn from its own generator seeded by `seed` (the
    /// env's RNG gives the seed at reset; a snapshot keeps it, so restoring rebuilds the same world).
    pub(crate) fn draw_episode_world(&self, seed: u64, track: &Track) -> EpisodeWorld {
        EpisodeWorld::draw(
            &self.randomization,
            &self.config,
            track,
            &mut ChaCha8Rng::seed_from_u64(seed),
        )
    }
}

/// One robot and its episode bookkeeping.
pub struct EnvState {
    /// Everything that evolves (a snapshot saves it, with the reference law's memory).
    state: SimState,
    /// The reference law, with its own memory (held Z, filtered curvature) of this episode.
    reference: Option<Box<dyn Policy>>,
    /// This episode's randomized world (None: every item off, the clean renderer draws the frame),
    /// drawn from `state.world_seed`.
    world: Option<EpisodeWorld>,
    /// The track of this episode (`state.track_index` and `state.track_seed` name it).
    track: Arc<Track>,
    /// The entry of the track list this environment runs at each reset (its index modulo the length).
    home_track: usize,
    scratch: RenderScratch,
    crossings: Vec<f64>,
    /// P's last positions, for the picture (`crate::view`); not in a snapshot.
    trail: crate::view::Trail,
}

/// The evolving state of one environment: what a snapshot saves besides the reference law's
/// memory (`crate::snapshot`). Scratch buffers stay out of it.
#[derive(Clone, Debug, PartialEq, bincode::Encode, bincode::Decode)]
pub(crate) struct SimState {
    pub(crate) pose: Pose,
    /// The camera's pan angle (rad, left positive; 0 after a reset).
    pub(crate) pan: f64,
    #[bincode(with_serde)]
    rng: ChaCha8Rng,
    step: u32,
    episode: u32,
    time: f64,
    progress: f64,
    last_s: f64,
    /// κ·e at the last observation (the v1 reward averages it over the step's two ends).
    last_bend: f64,
    lost_for: f64,
    /// The piece P was nearest to after the last step (a hint for the next projection).
    last_piece: u64,
    stats: EpisodeStats,
    lighting: Lighting,
    /// Slip and latency of the episode, and the actions waiting out the latency.
    pub(crate) robot: RobotState,
    /// The last step ended the episode (terminated or truncated) and no reset followed yet.
    pub(crate) ended: bool,
    /// The seed this episode's randomized world was drawn from (None: every item off). The world
    /// itself (`EnvState::world`) is rebuilt from it when a snapshot is restored.
    pub(crate) world_seed: Option<u64>,
    /// The entry of the track list this episode runs.
    pub(crate) track_index: u32,
    /// The seed of this episode's track when it is random (drawn at the reset for a random track
    /// without a seed); the track (`EnvState::track`) is rebuilt from it when a snapshot is restored.
    pub(crate) track_seed: Option<u64>,
}

impl SimState {
    /// Projects P onto `track` (near the last piece) and, after a step, advances the progress
    /// along the centre line and the time the line has been out of view.
    fn follow_track(&mut self, track: &Track, visible: bool, dt: f64) -> Projection {
        let projection = track.project_near(
            Vec2::new(self.pose.x, self.pose.y),
            self.last_piece as usize,
        );
        self.last_piece = projection.piece as u64;
        let mut ds = projection.s - self.last_s;
        if track.is_closed() {
            // The foot crossed the start of a closed track: the short way round is the step.
            let half = track.length() / 2.0;
            if ds > half {
                ds -= track.length();
            } else if ds < -half {
                ds += track.length();
            }
        }
        self.last_s = projection.s;
        if self.step > 0 {
            self.progress += ds;
            self.lost_for = if visible { 0.0 } else { self.lost_for + dt };
        }
        projection
    }

    /// The step's reward (0 at a reset), from the progress since `progress_before` and κ·e
    /// averaged over the step's two ends.
    fn reward(&mut self, cfg: &EnvConfig, projection: &Projection, progress_before: f64) -> f64 {
        let lateral = projection.signed_distance;
        let bend = projection.curvature * lateral;
        let reward = if self.step > 0 {
            step_reward(
                cfg,
                self.progress - progress_before,
                (self.last_bend + bend) / 2.0,
                lateral,
            )
        } else {
            0.0
        };
        self.last_bend = bend;
        reward
    }
}

/// Whether this observation ends the episode, and how (`TerminationConfig`, `max_steps`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Ending {
    terminated: bool,
    /// The termination is the end of an open track: the line is done, not lost.
    end_of_track: bool,
    truncated: bool,
}

impl Ending {
    /// `near_view_m`: where the episode's camera starts to see, ahead of P (asked only when an
    /// open track's line is out of the frame).
    fn decide(
        cfg: &EnvConfig,
        st: &SimState,
        track: &Track,
        seen: (&Projection, bool),
        near_view_m: impl FnOnce() -> f64,
    ) -> Ending {
        let (projection, visible) = seen;
        let too_far = projection.signed_distance.abs() > cfg.termination.max_lateral_m;
        let lost = st.lost_for >= cfg.termination.lost_timeout_s - 1e-9;
        // The end of an open track: the line is out of the frame with less of it left ahead of
        // P's foot than the nearest ground the camera sees, so no view along the track can hold
        // any of it (the line ran out, the robot did not leave it).
        let end_of_track = !track.is_closed()
            && !visible
            && !too_far
            && track.length() - projection.s <= near_view_m();
        Ending {
            terminated: lost || too_far || end_of_track,
            end_of_track,
            truncated: cfg.max_steps > 0 && st.step >= cfg.max_steps,
        }
    }
}

/// What one observation measured, for its record.
struct Reading {
    /// The commanded (v, ω) of the step (0, 0 at a reset).
    commanded: (f64, f64),
    /// The (v, ω) the robot really moved with (slip applied).
    actual: (f64, f64),
    visible: bool,
    projection: Projection,
    ending: Ending,
    reward: f64,
    z_exact: f64,
    reference: Action,
}

impl EnvState {
    fn new(index: usize, world: &World) -> EnvState {
        let home_track = world.config.track.index_for_env(index);
        let (track_seed, track) = world.tracks[home_track].initial();
        EnvState {
            state: SimState {
                pose: Pose::default(),
                pan: 0.0,
                rng: ChaCha8Rng::seed_from_u64(index as u64),
                step: 0,
                episode: 0,
                time: 0.0,
                progress: 0.0,
                last_s: 0.0,
                last_bend: 0.0,
                lost_for: 0.0,
                last_piece: 0,
                stats: EpisodeStats::default(),
                lighting: Lighting::default(),
                robot: RobotState::default(),
                ended: false,
                world_seed: None,
                track_index: home_track as u32,
                track_seed,
            },
            reference: None,
            world: None,
            track,
            home_track,
            scratch: RenderScratch::default(),
            crossings: Vec::new(),
            trail: Default::default(),
        }
    }

    fn reset(
        &mut self,
        world: &World,
        seed: Option<u64>,
        frame: &mut [u8],
        record: &mut EnvRecord,
    ) {
        let st = &mut self.state;
        if let Some(seed) = seed {
            st.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        // A track drawn per episode takes the first draw of the episode; a fixed track draws nothing.
        let entry = &world.tracks[self.home_track];
        (st.track_seed, self.track) = entry.draw(&mut st.rng);
        st.track_index = self.home_track as u32;
        let track = &*self.track;
        let start = &world.config.start;
        let s0 = if start.random_progress {
            st.rng.random::<f64>() * track.length()
        } else {
            0.0
        };
        let lateral = start.lateral_offset_m + start.lateral_std_m * normal(&mut st.rng);
        let heading_error = start.heading_offset_rad + start.heading_std_rad * normal(&mut st.rng);
        let (p, heading, _) = track.pose_at(s0);
        let left = Vec2::new(-heading.sin(), heading.cos());
        let p = p + left * lateral;
        st.pose = Pose {
            x: p.x,
            y: p.y,
            theta: heading + heading_error,
        };
        st.pan = 0.0;
        self.trail.clear();
        st.step = 0;
        st.episode += 1;
        st.time = 0.0;
        st.progress = 0.0;
        let start = track.project(p);
        (st.last_s, st.last_piece) = (start.s, start.piece as u64);
        st.lost_for = 0.0;
        if let Some(law) = &mut self.reference {
            law.reset();
        }
        st.stats = EpisodeStats::default();
        st.lighting = world.sensor.draw_lighting(&mut st.rng);
        st.robot
            .reset(&world.config.randomization.robot(), &mut st.rng);
        st.ended = false;
        // Drawn after everything else, so a clean world consumes the RNG exactly as before: one
        // seed from the env's RNG, the world from a generator of its own (a snapshot keeps the seed).
        st.world_seed = world.randomization.any().then(|| st.rng.random::<u64>());
        self.world = st
            .world_seed
            .map(|seed| world.draw_episode_world(seed, track));
        self.observe(world, frame, record, (0.0, 0.0), (0.0, 0.0), 0.0);
    }

    fn step(
        &mut self,
        world: &World,
        action: PendingAction,
        frame: &mut [u8],
        record: &mut EnvRecord,
    ) {
        let cfg = &world.config;
        let st = &mut self.state;
        self.trail.push(st.pose.x, st.pose.y);
        let PendingAction { omega, v, pan } = st.robot.delay(action);
        let v = v.unwrap_or(cfg.v0);
        let (v, omega) = match &cfg.wheel_limits {
            Some(limits) => apply_wheel_limits(v, omega, limits),
            None => (v, omega),
        };
        let (v_actual, omega_actual) =
            st.robot
                .actuate(&cfg.randomization.robot(), v, omega, &mut st.rng);
        st.pose = st.pose.advance(v_actual, omega_actual, cfg.dt);
        if let Some(target) = pan {
            st.pan = cfg.camera.pan.step(st.pan, target, cfg.dt);
        }
        st.step += 1;
        st.time = st.step as f64 * cfg.dt;
        let before = st.progress;
        st.stats.observe_step(v, omega);
        self.observe(
            world,
            frame,
            record,
            (v, omega),
            (v_actual, omega_actual),
            before,
        );
        self.state.ended = record.terminated != 0 || record.truncated != 0;
    }

    /// Renders the frame and fills the record for the current pose. The order of the parts is
    /// the order in which they draw from the env's RNG (render, then sensor noise).
    fn observe(
        &mut self,
        world: &World,
        frame: &mut [u8],
        record: &mut EnvRecord,
        commanded: (f64, f64),
        actual: (f64, f64),
        progress_before: f64,
    ) {
        let cfg = &world.config;
        let visible = self.render(world, frame, commanded);
        let projection = self.state.follow_track(&self.track, visible, cfg.dt);
        self.state.stats.observe_state(projection.signed_distance);
        let near_view_m = || {
            let camera = self.world.as_ref().map_or(&cfg.camera, |w| w.camera());
            camera.ground_coverage().0
        };
        let ending = Ending::decide(
            cfg,
            &self.state,
            &self.track,
            (&projection, visible),
            near_view_m,
        );
        let reward = self.state.reward(cfg, &projection, progress_before);
        let z_exact = world
            .exact
            .z(
                &self.track,
                &self.state.pose,
                cfg.reference_horizon_m,
                &mut self.crossings,
            )
            .unwrap_or(f64::NAN);
        let reference = self.run_reference(world, frame);
        *record = self.record(
            world,
            Reading {
                commanded,
                actual,
                visible,
                projection,
                ending,
                reward,
                z_exact,
                reference,
            },
        );
    }

    /// Draws the camera frame at the current pose (with the sensor's noise) and says whether the
    /// line is in it. `(v, omega)`: the commanded motion, for the randomized world's motion blur.
    fn render(&mut self, world: &World, frame: &mut [u8], (v, omega): (f64, f64)) -> bool {
        let st = &mut self.state;
        let visible = match &mut self.world {
            Some(episode) => episode.render(
                &st.pose,
                st.pan,
                (v, omega),
                frame,
                &mut self.scratch,
                &mut st.rng,
            ),
            None => world.renderer.render_panned(
                &self.track,
                &st.pose,
                st.pan,
                frame,
                &mut self.scratch,
            ),
        };
        world.sensor.apply(
            frame,
            world.config.camera.width as usize,
            &st.lighting,
            &mut st.rng,
        );
        visible
    }

    /// The reference law's action on this frame (NaN everywhere without a law). An
    /// exact-perception law reads the true line at its own (maybe adaptive) horizon.
    fn run_reference(&mut self, world: &World, frame: &[u8]) -> Action {
        let Some(law) = &mut self.reference else {
            return Action {
                v: f64::NAN,
                omega: f64::NAN,
                pan: None,
            };
        };
        let pose = &self.state.pose;
        let exact = (world.config.reference_perception == Perception::Exact).then(|| {
            world
                .exact
                .view(&self.track, pose, law.horizon_m(), &mut self.crossings)
        });
        law.act(&Observation {
            frame,
            exact,
            pan: self.state.pan,
        })
    }

    /// The record of this observation: the reading, the pose and the episode's figures so far.
    fn record(&self, world: &World, r: Reading) -> EnvRecord {
        let st = &self.state;
        let track = &*self.track;
        let figures = st.stats.figures();
        let d = self.world.as_ref().map_or(&world.clean_draws, |w| &w.draws);
        let (v, omega) = r.commanded;
        let (v_actual, omega_actual) = r.actual;
        EnvRecord {
            reward: r.reward,
            x: st.pose.x,
            y: st.pose.y,
            theta: st.pose.theta,
            v,
            omega,
            lateral_error: r.projection.signed_distance,
            progress: st.progress,
            curvature: r.projection.curvature,
            z_exact: r.z_exact,
            reference_omega: r.reference.omega,
            reference_v: r.reference.v,
            reference_pan: r.reference.pan.unwrap_or(if self.reference.is_some() {
                st.pan
            } else {
                f64::NAN
            }),
            pan: st.pan,
            time: st.time,
            mean_abs_error: figures.mean_abs_error_m,
            rms_error: figures.rms_error_m,
            max_abs_error: figures.max_abs_error_m,
            effort: figures.effort,
            mean_speed: figures.mean_speed_m_s,
            laps: if track.is_closed() {
                st.progress / track.length()
            } else {
                f64::NAN
            },
            v_actual,
            omega_actual,
            slip: st.robot.slip,
            world: *d,
            track_seed: st.track_seed.map_or(-1, |seed| seed as i64),
            track_index: i64::from(st.track_index),
            step: st.step,
            episode: st.episode,
            latency_steps: st.robot.latency,
            terminated: r.ending.terminated as u8,
            truncated: r.ending.truncated as u8,
            line_visible: r.visible as u8,
            end_of_track: r.ending.end_of_track as u8,
        }
    }

    /// The snapshot of this environment (`crate::snapshot` frames it).
    fn snapshot(&self) -> (&SimState, Option<Vec<u8>>) {
        (&self.state, self.reference.as_ref().map(|law| law.memory()))
    }

    /// Restores a checked snapshot (nothing is changed when the law refuses its memory).
    fn restore(
        &mut self,
        world: &World,
        state: SimState,
        law_memory: Option<&[u8]>,
    ) -> Result<(), String> {
        match (&mut self.reference, law_memory) {
            (Some(law), Some(memory)) => law.set_memory(memory)?,
            (None, None) => {}
            (Some(_), None) => {
                return Err("the snapshot has no reference law, this environment has one".into())
            }
            (None, Some(_)) => return Err(
                "the snapshot has a reference law's memory, this environment has no reference law"
                    .into(),
            ),
        }
        let same_track = (state.track_index, state.track_seed)
            == (self.state.track_index, self.state.track_seed);
        let track = if same_track {
            self.track.clone()
        } else {
            world
                .tracks
                .get(state.track_index as usize)
                .ok_or_else(|| {
                    format!(
                        "it runs track entry {}, this configuration has {}",
                        state.track_index,
                        world.tracks.len()
                    )
                })?
                .rebuild(state.track_seed)?
        };
        if !same_track || state.world_seed != self.state.world_seed {
            self.world = state
                .world_seed
                .map(|seed| world.draw_episode_world(seed, &track));
        }
        self.track = track;
        self.state = state;
        self.trail.clear();
        Ok(())
    }
}

/// The reward of a step that moved P's foot `ds` along the centre line and ended at lateral error
/// `lateral`, with `bend` = κ·e over the step (formulas and their reasons: `RewardConfig`).
fn step_reward(cfg: &EnvConfig, ds: f64, bend: f64, lateral: f64) -> f64 {
    let per_step = cfg.v0.abs().max(1e-9) * cfg.dt;
    let e = lateral / cfg.termination.max_lateral_m;
    let w = &cfg.reward;
    match w.version {
        RewardVersion::V0 => w.progress_weight * ds / per_step - w.lateral_weight * e * e,
        RewardVersion::V1 => {
            w.progress_weight * ds * (1.0 - bend) / per_step - w.lateral_weight * e * e
        }
    }
}

/// N environments on one world, stepped in parallel.
pub struct BatchEnv {
    world: Arc<World>,
    envs: Vec<EnvState>,
    pool: rayon::ThreadPool,
}

impl BatchEnv {
    /// `threads` = 0 uses one thread per core.
    pub fn new(
        config: EnvConfig,
        num_envs: usize,
        threads: usize,
        base_dir: &Path,
    ) -> Result<BatchEnv, ConfigError> {
        if !(1..=65536).contains(&num_envs) {
            return Err(ConfigError::new(
                "num_envs",
                format!("{num_envs} is outside the allowed range [1, 65536]"),
            ));
        }
        let world = Arc::new(World::new(config, base_dir)?);
        let envs = (0..num_envs).map(|i| EnvState::new(i, &world)).collect();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| ConfigError::new("threads", e.to_string()))?;
        Ok(BatchEnv { world, envs, pool })
    }

    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    pub fn config(&self) -> &EnvConfig {
        &self.world.config
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// The track environment `env` runs this episode.
    pub fn track(&self, env: usize) -> &Track {
        &self.envs[env].track
    }

    /// The entry of the track list environment `env` runs this episode, and the seed of its
    /// track when it is random.
    pub fn track_of(&self, env: usize) -> (usize, Option<u64>) {
        let st = &self.envs[env].state;
        (st.track_index as usize, st.track_seed)
    }

    /// The exact view of environment `env` at `horizon_m` on its own track.
    pub fn exact_view(&self, env: usize, horizon_m: f64, crossings: &mut Vec<f64>) -> ExactView {
        let e = &self.envs[env];
        self.world
            .exact
            .view(&e.track, &e.state.pose, horizon_m, crossings)
    }

    /// What the picture of environment `env` shows of it (`crate::view::draw`).
    pub fn watch(&self, env: usize) -> crate::view::Watched<'_> {
        let e = &self.envs[env];
        crate::view::Watched {
            track: &e.track,
            marks: e.world.as_ref().map(|w| w.marks()),
            pose: e.state.pose,
            pan: e.state.pan,
            trail: &e.trail,
        }
    }

    /// Bytes of one frame (`width × height`, row-major 8-bit grey).
    pub fn frame_len(&self) -> usize {
        self.world.renderer.frame_len()
    }

    pub fn pose(&self, env: usize) -> Pose {
        self.envs[env].state.pose
    }

    /// The camera's pan angle of environment `env` (rad).
    pub fn pan(&self, env: usize) -> f64 {
        self.envs[env].state.pan
    }

    /// With a law set, every record gets `reference_omega`: that law's ω on that very frame,
    /// each environment running its own copy of the law (built by the same code as `sim-server
    /// run`'s controller, memory reset with the episode). Takes effect from the next reset.
    pub fn set_reference(&mut self, law: Option<&ControllerSpec>) -> Result<(), ConfigError> {
        // The law is given the exact view when the configuration says so (see `observe`).
        if let Some(l) = law.filter(|l| l.perception != self.world.config.reference_perception) {
            return Err(ConfigError::new(
                "perception",
                format!(
                    "the reference law's perception `{}` differs from the configuration's reference_perception `{}`",
                    l.perception.name(),
                    self.world.config.reference_perception.name()
                ),
            ));
        }
        for env in &mut self.envs {
            env.reference = law.map(|l| l.build(&self.world.config)).transpose()?;
        }
        Ok(())
    }

    /// The reference law (environment 0's copy), for describing it.
    pub fn reference(&self) -> Option<&dyn Policy> {
        self.envs.first().and_then(|e| e.reference.as_deref())
    }

    /// The state snapshot of environment `env`: an opaque blob (`crate::snapshot`) that
    /// [`BatchEnv::set_states`] restores bit-exactly, into this or any environment of the same configuration.
    pub fn get_state(&self, env: usize) -> Vec<u8> {
        let (state, law_memory) = self.envs[env].snapshot();
        crate::snapshot::encode(&self.snapshot_context(), state, law_memory)
    }

    /// Restores environments from `(env, blob)` pairs. Every blob is checked before any
    /// environment changes: one that does not fit refuses the lot, naming its entry.
    pub fn set_states(&mut self, blobs: &[(usize, &[u8])]) -> Result<(), StepError> {
        let context = self.snapshot_context();
        // Entries are named by their env: `states[i]` is the state given for env i.
        let refuse = |env: usize, message: String| StepError {
            field: format!("states[{env}]"),
            message,
        };
        let mut decoded = Vec::with_capacity(blobs.len());
        for (i, &(env, blob)) in blobs.iter().enumerate() {
            if env >= self.envs.len() {
                return Err(refuse(
                    env,
                    format!("is for env {env}, outside [0, {}]", self.envs.len() - 1),
                ));
            }
            if blobs[..i].iter().any(|&(e, _)| e == env) {
                return Err(refuse(env, "is given twice".into()));
            }
            let (state, law_memory) = crate::snapshot::decode(blob, &context)
                .map_err(|why| refuse(env, format!("cannot be restored: {why}")))?;
            state
                .robot
                .check(&self.world.config.randomization.robot())
                .map_err(|why| refuse(env, format!("cannot be restored: {why}")))?;
            decoded.push((env, state, law_memory));
        }
        // The laws check their memories as they take them: on a refusal, put back what changed.
        let before: Vec<(SimState, Option<Vec<u8>>)> = decoded
            .iter()
            .map(|(env, ..)| {
                let (state, memory) = self.envs[*env].snapshot();
                (state.clone(), memory)
            })
            .collect();
        for (i, (env, state, law_memory)) in decoded.into_iter().enumerate() {
            if let Err(why) = self.envs[env].restore(&self.world, state, law_memory.as_deref()) {
                for ((env, ..), (state, memory)) in blobs.iter().zip(before).take(i) {
                    self.envs[*env]
                        .restore(&self.world, state, memory.as_deref())
                        .expect("an environment takes back its own state");
                }
                return Err(refuse(env, format!("cannot be restored: {why}")));
            }
        }
        Ok(())
    }

    /// Whether environment `env`'s last step ended its episode (no reset since).
    pub fn episode_ended(&self, env: usize) -> bool {
        self.envs[env].state.ended
    }

    fn snapshot_context(&self) -> String {
        crate::snapshot::context(
            &self.world.config,
            self.reference().map(|law| law.describe()),
        )
    }

    /// One command per environment, applied in parallel. Environment i writes
    /// `frames[i·frame_len .. (i+1)·frame_len]` and `records[i]`; `Keep` leaves both untouched.
    pub fn apply(
        &mut self,
        commands: &[EnvCommand],
        frames: &mut [u8],
        records: &mut [EnvRecord],
    ) -> Result<(), StepError> {
        let n = self.envs.len();
        let fl = self.frame_len();
        let size_error = |field: &str, got: usize, want: usize| StepError {
            field: field.into(),
            message: format!("has length {got}, expected {want}"),
        };
        if commands.len() != n {
            return Err(size_error("commands", commands.len(), n));
        }
        if frames.len() != n * fl {
            return Err(size_error("frames", frames.len(), n * fl));
        }
        if records.len() != n {
            return Err(size_error("records", records.len(), n));
        }
        for (i, cmd) in commands.iter().enumerate() {
            if let EnvCommand::Step { omega, v, pan } = *cmd {
                if let Some(pan) = pan.filter(|p| !p.is_finite() || p.abs() > std::f64::consts::PI)
                {
                    return Err(StepError {
                        field: format!("actions[{i}].pan"),
                        message: format!("{pan} is outside the allowed range [-π, π] rad"),
                    });
                }
                if !omega.is_finite() {
                    return Err(StepError {
                        field: format!("actions[{i}].omega"),
                        message: format!("{omega} is not a finite number"),
                    });
                }
                if let Some(v) = v.filter(|v| !v.is_finite() || v.abs() > 5.0) {
                    return Err(StepError {
                        field: format!("actions[{i}].v"),
                        message: format!("{v} is outside the allowed range [-5, 5] m/s"),
                    });
                }
            }
        }
        let world = &*self.world;
        let work = |(((env, cmd), frame), record): (
            ((&mut EnvState, &EnvCommand), &mut [u8]),
            &mut EnvRecord,
        )| match *cmd {
            EnvCommand::Step { omega, v, pan } => {
                env.step(world, PendingAction { omega, v, pan }, frame, record)
            }
            EnvCommand::Reset { seed } => env.reset(world, seed, frame, record),
            EnvCommand::Keep => {}
        };
        let envs = &mut self.envs;
        if self.pool.current_num_threads() <= 1 || n == 1 {
            envs.iter_mut()
                .zip(commands)
                .zip(frames.chunks_exact_mut(fl))
                .zip(records.iter_mut())
                .for_each(work);
        } else {
            self.pool.install(|| {
                envs.par_iter_mut()
                    .zip(commands.par_iter())
                    .zip(frames.par_chunks_exact_mut(fl))
                    .zip(records.par_iter_mut())
                    .with_min_len(1)
                    .for_each(work)
            });
        }
        Ok(())
    }
}

/// A batch with its own buffers, for callers that do not bring shared memory (the CLI, tests, benchmarks).
pub struct OwnedBatch {
    pub env: BatchEnv,
    pub frames: Vec<u8>,
    pub records: Vec<EnvRecord>,
}

impl OwnedBatch {
    pub fn new(env: BatchEnv) -> OwnedBatch {
        let (n, fl) = (env.num_envs(), env.frame_len());
        OwnedBatch {
            env,
            frames: vec![0; n * fl],
            records: vec![EnvRecord::default(); n],
        }
    }

    pub fn apply(&mut self, commands: &[EnvCommand]) -> Result<(), StepError> {
        self.env
            .apply(commands, &mut self.frames, &mut self.records)
    }

    pub fn frame(&self, env: usize) -> &[u8] {
        let fl = self.env.frame_len();
        &self.frames[env * fl..(env + 1) * fl]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle_config() -> EnvConfig {
        EnvConfig {
            track: "circle:radius=0.8".parse().unwrap(),
            max_steps: 50,
            ..Default::default()
        }
    }

    #[test]
    fn reset_puts_p_on_the_line_at_the_start_with_zero_reward() {
        let mut b = OwnedBatch::new(BatchEnv::new(circle_config(), 2, 1, Path::new(".")).unwrap());
        b.apply(&[EnvCommand::Reset { seed: Some(1) }, EnvCommand::Keep])
            .unwrap();
        let r = b.records[0];
        assert!((r.x - 0.8).abs() < 1e-12 && r.y.abs() < 1e-12);
        assert!(
            r.lateral_error.abs() < 1e-12
                && r.reward == 0.0
                && r.line_visible == 1
                && r.episode == 1
        );
        assert_eq!(
            b.records[1],
            EnvRecord::default(),
            "Keep leaves the record untouched"
        );
        assert!(
            b.frame(1).iter().all(|&p| p == 0),
            "Keep leaves the frame untouched"
        );
    }

    #[test]
    fn nan_action_is_rejected_naming_the_env_and_nothing_changes() {
        let mut b = OwnedBatch::new(BatchEnv::new(circle_config(), 3, 1, Path::new(".")).unwrap());
        b.apply(&[EnvCommand::Reset { seed: Some(0) }; 3]).unwrap();
        let snapshot = |b: &OwnedBatch| {
            (
                b.frames.clone(),
                b.records
                    .iter()
                    .flat_map(EnvRecord::to_bytes)
                    .collect::<Vec<u8>>(),
            )
        };
        let before = snapshot(&b);
        let bad = [
            EnvCommand::Step {
                omega: 0.0,
                v: None,
                pan: None,
            },
            EnvCommand::Step {
                omega: 0.0,
                v: None,
                pan: None,
            },
            EnvCommand::Step {
                omega: f64::NAN,
                v: None,
                pan: None,
            },
        ];
        let e = b.apply(&bad).unwrap_err();
        assert_eq!(e.field, "actions[2].omega");
        assert!(
            snapshot(&b) == before,
            "a rejected batch changed a frame or a record"
        );
    }

    #[test]
    fn a_bad_pan_is_rejected_naming_the_env_and_the_range_and_a_good_one_moves_at_the_rate_limit() {
        let mut b = OwnedBatch::new(BatchEnv::new(circle_config(), 2, 1, Path::new(".")).unwrap());
        b.apply(&[EnvCommand::Reset { seed: Some(0) }; 2]).unwrap();
        let before = b.records.clone();
        for bad in [f64::NAN, 4.0] {
            let e = b
                .apply(&[
                    EnvCommand::Step {
                        omega: 0.0,
                        v: None,
                        pan: None,
                    },
                    EnvCommand::Step {
                        omega: 0.0,
                        v: None,
                        pan: Some(bad),
                    },
                ])
                .unwrap_err();
            assert_eq!(e.field, "actions[1].pan");
            assert!(e.message.contains("[-π, π]"), "{}", e.message);
        }
        assert!(b
            .records
            .iter()
            .zip(&before)
            .all(|(a, b)| a.to_bytes() == b.to_bytes()));
        b.apply(&[
            EnvCommand::Step {
                omega: 0.0,
                v: None,
                pan: Some(1.0),
            },
            EnvCommand::Step {
                omega: 0.0,
                v: None,
                pan: None,
            },
        ])
        .unwrap();
        let step = 360f64.to_radians() * circle_config().dt;
        assert!((b.records[0].pan - step).abs() < 1e-12 && b.records[1].pan == 0.0);
    }

    #[test]
    fn truncation_and_termination_are_separate() {
        let mut cfg = circle_config();
        cfg.max_steps = 3;
        let mut b = OwnedBatch::new(BatchEnv::new(cfg, 1, 1, Path::new(".")).unwrap());
        b.apply(&[EnvCommand::Reset { seed: Some(0) }]).unwrap();
        for i in 1..=3 {
            b.apply(&[EnvCommand::Step {
                omega: 0.25,
                v: None,
                pan: None,
            }])
            .unwrap();
            assert_eq!(b.records[0].truncated == 1, i == 3);
            assert_eq!(b.records[0].terminated, 0);
        }
        // Driving straight off a circle loses the line: terminated, with truncation off.
        let mut cfg = circle_config();
        cfg.max_steps = 0;
        let mut b = OwnedBatch::new(BatchEnv::new(cfg, 1, 1, Path::new(".")).unwrap());
        b.apply(&[EnvCommand::Reset { seed: Some(0) }]).unwrap();
        let mut steps = 0;
        while b.records[0].terminated == 0 {
            b.apply(&[EnvCommand::Step {
                omega: 0.0,
                v: None,
                pan: None,
            }])
            .unwrap();
            steps += 1;
            assert!(steps < 500);
        }
        assert_eq!(b.records[0].truncated, 0);
    }

    #[test]
    fn following_the_circle_exactly_earns_one_per_step() {
        let mut b = OwnedBatch::new(BatchEnv::new(circle_config(), 1, 1, Path::new(".")).unwrap());
        b.apply(&[EnvCommand::Reset { seed: Some(0) }]).unwrap();
        b.apply(&[EnvCommand::Step {
            omega: 0.2 / 0.8,
            v: None,
            pan: None,
        }])
        .unwrap();
        let r = b.records[0];
        assert!(r.lateral_error.abs() < 1e-12);
        assert!((r.reward - 1.0).abs() < 1e-9, "reward {}", r.reward);
        assert!((r.progress - 0.2 * 0.04).abs() < 1e-12);
    }
}
