//! Policies that act on camera images.
