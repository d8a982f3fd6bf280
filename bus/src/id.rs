//! Session and controller ids: the protocol takes them from its caller, and
//! the processes on a bus draw them here.

/// A random, non-zero id (seeded by the OS through `RandomState`, mixed with
/// the time and process id), used for plant sessions and controller ids.
pub fn random_id() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0));
    h.write_u32(std::process::id());
    h.finish().max(1)
}
