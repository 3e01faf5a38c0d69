//! The per-environment record written after every reset and step, straight into the
//! caller's buffer (shared memory for the server). Fixed `#[repr(C)]` layout, 8-byte aligned,
//! read by numpy as a structured dtype: field order and types are part of the protocol.
//!
//! The field list is written once, in the two `record_struct!` invocations below: the macro
//! derives the handshake's field table ([`EnvRecord::fields`], from which the client builds its
//! numpy dtype and its info keys) and the bytes ([`EnvRecord::to_bytes`]) from it.

use crate::EnvConfig;

/// A type that can be a field of the record: how it is named in the handshake's field table and
/// how its bytes are laid out.
pub trait RecordField {
    /// Appends `(name, offset, numpy type code)` of this field (of every field inside it, for a
    /// nested record struct, named `<name>_<field>`).
    fn describe(name: &str, offset: usize, out: &mut Vec<(String, usize, &'static str)>);
    /// Appends the field's bytes as laid out in memory.
    fn put(&self, out: &mut Vec<u8>);
}

macro_rules! scalar_field {
    ($($t:ty => $code:literal),* $(,)?) => {$(
        impl RecordField for $t {
            fn describe(name: &str, offset: usize, out: &mut Vec<(String, usize, &'static str)>) {
                out.push((name.to_string(), offset, $code));
            }
            fn put(&self, out: &mut Vec<u8>) {
                out.extend(self.to_ne_bytes());
            }
        }
    )*};
}
scalar_field!(f64 => "<f8", u64 => "<u8", i64 => "<i8", u32 => "<u4", u8 => "u1");

/// Padding: in the bytes, not in the field table (the dtype's item size covers it).
impl<const N: usize> RecordField for [u8; N] {
    fn describe(_: &str, _: usize, _: &mut Vec<(String, usize, &'static str)>) {}
    fn put(&self, out: &mut Vec<u8>) {
        out.extend(self);
    }
}

/// A `#[repr(C)]` struct whose fields are listed once: it gets [`RecordField`] (so it can nest),
/// `fields()` (the handshake's table) and `to_bytes()` (for bitwise comparisons, NaN-safe).
macro_rules! record_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$field_meta:meta])* pub $field:ident : $ty:ty, )*
        }
    ) => {
        $(#[$meta])*
        #[repr(C)]
        pub struct $name {
            $( $(#[$field_meta])* pub $field: $ty, )*
        }

        impl RecordField for $name {
            fn describe(name: &str, offset: usize, out: &mut Vec<(String, usize, &'static str)>) {
                $(
                    let field = stringify!($field);
                    let full = if name.is_empty() { field.to_string() } else { format!("{name}_{field}") };
                    <$ty as RecordField>::describe(&full, offset + std::mem::offset_of!($name, $field), out);
                )*
            }
            fn put(&self, out: &mut Vec<u8>) {
                $( self.$field.put(out); )*
            }
        }

        impl $name {
            /// Every field's name, offset and numpy type code, in layout order (nested structs
            /// flattened as `<field>_<inner field>`; padding left out).
            pub fn fields() -> Vec<(String, usize, &'static str)> {
                let mut out = Vec::new();
                <Self as RecordField>::describe("", 0, &mut out);
                out
            }

            /// The bytes as laid out in memory, for bitwise comparisons (NaN-safe, unlike `==`).
            pub fn to_bytes(&self) -> Vec<u8> {
                let mut out = Vec::with_capacity(std::mem::size_of::<Self>());
                self.put(&mut out);
                out
            }
        }
    };
}

record_struct! {
    /// What an episode drew, as the records report it (`world_*` in the record's field list): the
    /// values in force, the configured ones where an item is off. `metrics.json`'s `world`.
    #[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
    pub struct WorldDraws {
        /// Width of the painted line (m).
        pub line_width_m: f64,
        /// Grey level of the line (before exposure and gain).
        pub line_level: f64,
        /// Grey level of the ground (before its texture, exposure and gain).
        pub ground_level: f64,
        /// Worn gaps in the line.
        pub gaps: f64,
        /// Lines crossing the track (and junction stubs).
        pub crossings: f64,
        /// Parallel distractor lines.
        pub distractors: f64,
        /// White patches (paper, tape, glare).
        pub patches: f64,
        /// Amplitude of the ground texture (grey levels; 0: plain ground).
        pub texture_contrast: f64,
        /// Shadows cast across the track.
        pub shadows: f64,
        /// The camera's mount height (m).
        pub camera_height_m: f64,
        /// The camera's tilt (degrees).
        pub tilt_deg: f64,
        /// The mount's fixed pan offset (degrees).
        pub pan_offset_deg: f64,
        /// The camera's horizontal field of view (degrees).
        pub hfov_deg: f64,
        /// The lens's radial distortion k1.
        pub k1: f64,
        /// The lens's radial distortion k2.
        pub k2: f64,
        /// Exposure time (ms) over which the frame integrates the motion.
        pub exposure_ms: f64,
        /// Brightness multiplier of the exposure error (2^stops).
        pub brightness: f64,
        /// Camera gain (dB).
        pub gain_db: f64,
        /// Motion blur of this frame (pixels).
        pub blur_px: f64,
    }
}

record_struct! {
    /// One environment's state after a step or a reset.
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
        /// Exact Z (m) at the reference horizon from the true geometry: the centre line's crossing
        /// nearest the axis within the view, or, where the centre is beyond the view's edge and the
        /// line half in view, the middle of its part within the view; NaN if none of it is in view.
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
        /// The randomized world in force (`EnvConfig::randomization`; the configured values where
        /// an item is off), `world_*` in the field table.
        pub world: WorldDraws,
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
        /// 1 when the episode ended for good (line lost, P too far, or P at the end of an open
        /// track: `end_of_track`); 0 otherwise.
        pub terminated: u8,
        /// 1 when the time limit cut the episode; 0 otherwise.
        pub truncated: u8,
        /// 1 when any part of the line is in the frame.
        pub line_visible: u8,
        /// 1 when the episode terminated at the end of an open track: the line out of the frame
        /// with less of it left ahead of P than the nearest ground the camera sees (the line ran
        /// out, a completion, not a loss); 0 otherwise.
        pub end_of_track: u8,
    }
}

impl EnvRecord {
    pub const SIZE: usize = std::mem::size_of::<EnvRecord>();

    /// The record from its memory image (what [`EnvRecord::to_bytes`] gives and the client's
    /// numpy row holds), or None when `bytes` has another length.
    pub fn from_bytes(bytes: &[u8]) -> Option<EnvRecord> {
        (bytes.len() == Self::SIZE).then(|| {
            // SAFETY: `EnvRecord` is `repr(C)` of floats, integers and byte arrays only, so every
            // bit pattern of its size is a valid value; `read_unaligned` needs no alignment.
            unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<EnvRecord>()) }
        })
    }
}

impl WorldDraws {
    /// The clean world's values: the configured line and camera, nothing added.
    pub fn clean(config: &EnvConfig) -> WorldDraws {
        let cam = &config.camera;
        WorldDraws {
            line_width_m: config.line.width_m,
            line_level: config.line.line_level as f64,
            ground_level: config.line.ground_level as f64,
            camera_height_m: cam.mount_height_m,
            tilt_deg: cam.tilt_deg,
            hfov_deg: cam.hfov_deg,
            k1: cam.k1,
            k2: cam.k2,
            brightness: 1.0,
            ..Default::default()
        }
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

    #[test]
    fn the_field_table_tiles_the_record_in_order_with_unique_names() {
        let fields = EnvRecord::fields();
        let size = |code: &str| match code {
            "<f8" | "<u8" | "<i8" => 8,
            "<u4" => 4,
            "u1" => 1,
            other => panic!("unknown code {other}"),
        };
        let mut end = 0;
        for (name, offset, code) in &fields {
            assert_eq!(
                *offset, end,
                "{name} does not start where the previous field ends"
            );
            end = offset + size(code);
        }
        assert_eq!(
            end,
            EnvRecord::SIZE,
            "the fields fill the record, no padding"
        );
        let mut names: Vec<&str> = fields.iter().map(|f| f.0.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), fields.len(), "names are unique");
    }

    #[test]
    fn nested_draws_are_named_with_their_prefix_at_their_offset() {
        let fields = EnvRecord::fields();
        let first = fields.iter().find(|f| f.0 == "world_line_width_m").unwrap();
        assert_eq!(first.1, std::mem::offset_of!(EnvRecord, world));
        let blur = fields.iter().find(|f| f.0 == "world_blur_px").unwrap();
        assert_eq!(
            blur.1,
            std::mem::offset_of!(EnvRecord, world) + std::mem::offset_of!(WorldDraws, blur_px)
        );
        assert_eq!(
            fields.iter().filter(|f| f.0.starts_with("world_")).count(),
            19
        );
    }

    #[test]
    fn to_bytes_is_the_memory_image() {
        let mut r = EnvRecord {
            x: 1.5,
            step: 7,
            line_visible: 1,
            ..Default::default()
        };
        r.world.blur_px = f64::NAN;
        let image = unsafe {
            std::slice::from_raw_parts(&r as *const EnvRecord as *const u8, EnvRecord::SIZE)
        };
        assert_eq!(r.to_bytes(), image);
    }

    #[test]
    fn from_bytes_reads_back_the_memory_image_and_refuses_another_length() {
        let r = EnvRecord {
            x: -2.25,
            episode: 3,
            track_seed: -1,
            terminated: 1,
            ..Default::default()
        };
        let back = EnvRecord::from_bytes(&r.to_bytes()).unwrap();
        assert_eq!(back.to_bytes(), r.to_bytes());
        assert!(EnvRecord::from_bytes(&r.to_bytes()[1..]).is_none());
    }
}
