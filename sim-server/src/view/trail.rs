//! The robot's recent path: a ring of its last positions, pushed once per step (a copy of two
//! numbers), drawn behind the robot. Not part of a snapshot: a restore starts it afresh.

use std::collections::VecDeque;

/// Positions kept (4 s at the default 25 Hz).
pub const TRAIL_LEN: usize = 100;

#[derive(Clone, Debug, Default)]
pub struct Trail {
    points: VecDeque<[f32; 2]>,
}

impl Trail {
    /// Empties the trail (a reset or a restore).
    pub fn clear(&mut self) {
        self.points.clear();
    }

    /// Appends P's position, dropping the oldest past [`TRAIL_LEN`].
    #[inline]
    pub fn push(&mut self, x: f64, y: f64) {
        if self.points.len() == TRAIL_LEN {
            self.points.pop_front();
        }
        self.points.push_back([x as f32, y as f32]);
    }

    /// Oldest first.
    pub fn points(&self) -> impl Iterator<Item = [f32; 2]> + '_ {
        self.points.iter().copied()
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trail_keeps_the_last_positions_oldest_first() {
        let mut t = Trail::default();
        for i in 0..(TRAIL_LEN + 5) {
            t.push(i as f64, 0.0);
        }
        assert_eq!(t.len(), TRAIL_LEN);
        assert_eq!(t.points().next(), Some([5.0, 0.0]));
        t.clear();
        assert!(t.is_empty());
    }
}
