//! A law's memory of the episode as bytes (bincode 2), for the environment's state snapshots.

use bincode::{Decode, Encode};

fn config() -> impl bincode::config::Config {
    bincode::config::standard()
        .with_fixed_int_encoding()
        .with_limit::<4096>()
}

/// The encoded memory.
pub(crate) fn encode<T: Encode>(memory: &T) -> Vec<u8> {
    bincode::encode_to_vec(memory, config())
        .expect("a law's memory is plain numbers and always encodes")
}

/// The memory back, or why not (every byte must be used: a law's memory never has extra bytes).
pub(crate) fn decode<T: Decode<()>>(bytes: &[u8]) -> Result<T, String> {
    let (memory, used) = bincode::decode_from_slice(bytes, config())
        .map_err(|e| format!("the reference law's memory does not decode: {e}"))?;
    if used != bytes.len() {
        return Err(format!(
            "the reference law's memory has {} bytes, {used} expected",
            bytes.len()
        ));
    }
    Ok(memory)
}

#[cfg(test)]
mod tests {
    use crate::perception::HeldMeasurement;

    #[test]
    fn a_memory_round_trips_and_a_short_or_long_one_is_refused() {
        let mut held = HeldMeasurement::default();
        held.update(Some(0.01));
        let bytes = super::encode(&(held, 2.5f64));
        assert_eq!(
            super::decode::<(HeldMeasurement, f64)>(&bytes).unwrap(),
            (held, 2.5)
        );
        assert!(super::decode::<(HeldMeasurement, f64)>(&bytes[..bytes.len() - 1]).is_err());
        assert!(super::decode::<HeldMeasurement>(&bytes)
            .unwrap_err()
            .contains("expected"));
    }
}
