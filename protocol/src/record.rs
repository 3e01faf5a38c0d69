//! The per-environment record written after every reset and step, straight into the
//! caller's buffer (shared memory for the server). Fixed `#[repr(C)]` layout, 8-byte aligned,
//! read by numpy as a structured dtype: field order and types are part of the protocol.

/// One environment's state after a step or a reset.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnvRecord {
    /// Reward earned by the step (0 after a reset).
    pub reward: f64,
    /// Pose of P in the world frame (m, m, rad; θ unwrapped).
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// Forward speed and angular velocity applied during the step (the action, after the
    /// latency and the wheel limits; the motion actually made is `v_actual`, `omega_actual`).
    pub v: f64,
    pub omega: f64,
    /// Signed distance of P from the line's centre (m), positive when P is left of the line.
    pub lateral_error: f64,
    /// Arc length travelled along the line since the reset (m), unwrapped across laps.
    pub progress: f64,
    /// Curvature of the line at the point nearest to P (1/m, positive turning left).
    pub curvature: f64,
    /// Exact Z (m) at the reference horizon from the true geometry; NaN if the horizon misses the line.
    pub z_exact: f64,
    /// The angular velocity the configured reference law (`EnvConfig::reference_law`) takes on
    /// this very frame (filled when the batch has a reference; NaN otherwise).
    pub reference_omega: f64,
    /// The reference law's forward speed on this frame (m/s; NaN without a reference).
    pub reference_v: f64,
    /// The pan angle the reference law asks for on this frame (rad; a law that does not pan holds
    /// the camera where it is; NaN without a reference).
    pub reference_pan: f64,
    /// The camera's pan angle for this frame (rad, left positive).
    pub pan: f64,
    /// Simulated time since the reset (s).
    pub time: f64,
    // The episode's figures so far (states s0..s_t since the reset, commands 1..t), kept by
    // `sim-server`'s `EpisodeStats`: the one definition behind `sim-server run` and the benchmark.
    /// Mean |lateral error| over the states (m).
    pub mean_abs_error: f64,
    /// Root mean square lateral error over the states (m).
    pub rms_error: f64,
    /// Largest |lateral error| over the states (m).
    pub max_abs_error: f64,
    /// Mean |ω_i − ω_{i−1}| over consecutive applied commands (rad/s; 0 before the second step).
    pub effort: f64,
    /// Mean applied forward speed (m/s; 0 before the first step).
    pub mean_speed: f64,
    /// Progress divided by the track length on closed tracks; NaN on open ones.
    pub laps: f64,
    // The robot randomization (`randomization.robot`): what the episode drew and the motion made.
    /// The forward speed and angular velocity the robot actually made during the step, after
    /// slip and actuator noise (equal to `v`, `omega` when these are off).
    pub v_actual: f64,
    pub omega_actual: f64,
    /// The episode's wheel-slip fraction (0 when off).
    pub slip: f64,
    // The randomized world in force (`EnvConfig::randomization`; the configured values where an item is off).
    /// Width of the painted line this episode (m).
    pub world_line_width_m: f64,
    /// Grey level of the line this episode (before exposure and gain).
    pub world_line_level: f64,
    /// Grey level of the ground this episode (before its texture, exposure and gain).
    pub world_ground_level: f64,
    /// Worn gaps in the line this episode.
    pub world_gaps: f64,
    /// Lines crossing the track (and junction stubs) this episode.
    pub world_crossings: f64,
    /// Parallel distractor lines this episode.
    pub world_distractors: f64,
    /// White patches (paper, tape, glare) this episode.
    pub world_patches: f64,
    /// Amplitude of the ground texture (grey levels; 0: plain ground).
    pub world_texture_contrast: f64,
    /// Shadows cast across the track this episode.
    pub world_shadows: f64,
    /// The camera's mount height this episode (m).
    pub world_camera_height_m: f64,
    /// The camera's tilt this episode (degrees).
    pub world_tilt_deg: f64,
    /// The mount's fixed pan offset this episode (degrees).
    pub world_pan_offset_deg: f64,
    /// The camera's horizontal field of view this episode (degrees).
    pub world_hfov_deg: f64,
    /// The lens's radial distortion k1 this episode.
    pub world_k1: f64,
    /// The lens's radial distortion k2 this episode.
    pub world_k2: f64,
    /// Exposure time (ms) over which the frame integrates the motion.
    pub world_exposure_ms: f64,
    /// Brightness multiplier of the exposure error this episode (2^stops).
    pub world_brightness: f64,
    /// Camera gain this episode (dB).
    pub world_gain_db: f64,
    /// Motion blur of this frame (pixels).
    pub world_blur_px: f64,
    /// The seed of this episode's track when it is random (`random:seed=K`'s K, or the seed a
    /// `random` track without a seed drew at the reset); -1 for other tracks.
    pub track_seed: i64,
    /// The entry of the configured track list this episode runs (env i: `i % len`; 0 for one track).
    pub track_index: i64,
    /// Steps since the reset.
    pub step: u32,
    /// Resets since the environment was created.
    pub episode: u32,
    /// The episode's action latency (control periods; 0 when off).
    pub latency_steps: u32,
    /// 1 when the episode ended for good (line lost, P too far); 0 otherwise.
    pub terminated: u8,
    /// 1 when the time limit cut the episode; 0 otherwise.
    pub truncated: u8,
    /// 1 when any part of the line is in the frame.
    pub line_visible: u8,
    pub _pad: [u8; 1],
}

impl EnvRecord {
    pub const SIZE: usize = std::mem::size_of::<EnvRecord>();

    /// The record's bytes as laid out in memory, for bitwise comparisons (NaN-safe, unlike `==`).
    pub fn to_bytes(&self) -> Vec<u8> {
        let floats = [
            self.reward,
            self.x,
            self.y,
            self.theta,
            self.v,
            self.omega,
            self.lateral_error,
            self.progress,
            self.curvature,
            self.z_exact,
            self.reference_omega,
            self.reference_v,
            self.reference_pan,
            self.pan,
            self.time,
            self.mean_abs_error,
            self.rms_error,
            self.max_abs_error,
            self.effort,
            self.mean_speed,
            self.laps,
            self.v_actual,
            self.omega_actual,
            self.slip,
            self.world_line_width_m,
            self.world_line_level,
            self.world_ground_level,
            self.world_gaps,
            self.world_crossings,
            self.world_distractors,
            self.world_patches,
            self.world_texture_contrast,
            self.world_shadows,
            self.world_camera_height_m,
            self.world_tilt_deg,
            self.world_pan_offset_deg,
            self.world_hfov_deg,
            self.world_k1,
            self.world_k2,
            self.world_exposure_ms,
            self.world_brightness,
            self.world_gain_db,
            self.world_blur_px,
        ];
        let mut out: Vec<u8> = floats.iter().flat_map(|f| f.to_ne_bytes()).collect();
        out.extend(self.track_seed.to_ne_bytes());
        out.extend(self.track_index.to_ne_bytes());
        out.extend(self.step.to_ne_bytes());
        out.extend(self.episode.to_ne_bytes());
        out.extend(self.latency_steps.to_ne_bytes());
        out.extend([self.terminated, self.truncated, self.line_visible]);
        out.extend(self._pad);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_fixed() {
        assert_eq!(EnvRecord::SIZE, (24 + 19 + 2) * 8 + 3 * 4 + 4);
        assert_eq!(std::mem::align_of::<EnvRecord>(), 8);
        assert_eq!(
            EnvRecord::default().to_bytes().len(),
            EnvRecord::SIZE,
            "no implicit padding"
        );
    }
}
