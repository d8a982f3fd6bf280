//! The bounds a served plant keeps (docs/protocol.md, "Bounded memory"):
//! how many requests each transport queues before it answers
//! [`Status::Busy`](crate::msg::Status::Busy), and how deep each
//! publish/subscribe stream is. The transports (`spherebot-bus`) configure
//! themselves from these constants and the page's tables are generated from
//! [`REQUEST_QUEUES`] and [`STREAMS`] (`cargo xtask docs`), so what is
//! documented is what runs. Nothing here allocates: the bounds are numbers.

/// Zenoh: commands a robot's plant queues (its `spherebot/<robot>/cmd`
/// queryable) while its thread is busy; the next query is answered `Busy`
/// at once, from Zenoh's receive task.
pub const ZENOH_ROBOT_QUEUE: usize = 64;
/// Zenoh: fleet commands a fleet plant queues (a fleet command may carry
/// 65 536 entries, 1 MiB: the queue holds at most 8 MiB of them).
pub const ZENOH_FLEET_QUEUE: usize = 8;
/// iceoryx2: commands a robot's plant buffers per controller (per publisher
/// of `…/command`, no safe overflow: a command is never overwritten; one
/// that does not fit is not delivered, and the sender's `send` says so).
pub const IOX_COMMAND_BUFFER: usize = 8;
/// iceoryx2: states a controller buffers (`…/state`, safe overflow: the
/// oldest is dropped).
pub const IOX_STATE_BUFFER: usize = 8;
/// iceoryx2: fleet commands a fleet plant buffers per controller (no safe
/// overflow), and fleet states a controller buffers (safe overflow).
pub const IOX_FLEET_BUFFER: usize = 4;
/// Zenoh: state publications a controller keeps (`spherebot/<robot>/state`, a
/// ring: the oldest is dropped).
pub const ZENOH_STATE_DEPTH: usize = 64;
/// Zenoh: liveliness changes a side keeps (controllers coming and going, at
/// the plant; the plant's token, at a controller; a ring: the oldest is dropped).
pub const ZENOH_LIVELINESS_DEPTH: usize = 64;
/// The documented bound of a plant's RSS growth under a flood of commands
/// (MiB), after a first flood as warm-up; `tests/python/test_protocol_conformance.py` checks it.
pub const FLOOD_RSS_GROWTH_MIB: usize = 16;

/// One bounded queue or stream, as docs/protocol.md lists it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bound {
    /// `iceoryx2` or `Zenoh`.
    pub transport: &'static str,
    /// What is queued, and where.
    pub what: &'static str,
    /// How many, at most.
    pub depth: usize,
    /// Per what (`robot`, `controller`, `subscriber`, …).
    pub per: &'static str,
    /// What happens to one more.
    pub when_full: &'static str,
}

/// The request queues: a full one never drops a request silently.
pub const REQUEST_QUEUES: [Bound; 4] = [
    Bound {
        transport: "Zenoh",
        what: "robot commands (`spherebot/<robot>/cmd`)",
        depth: ZENOH_ROBOT_QUEUE,
        per: "robot",
        when_full: "answered at once with `Busy` (detail = the capacity)",
    },
    Bound {
        transport: "Zenoh",
        what: "fleet commands (`spherebot/<fleet>/fleet`)",
        depth: ZENOH_FLEET_QUEUE,
        per: "fleet",
        when_full: "answered at once with `Busy` (detail = the capacity)",
    },
    Bound {
        transport: "iceoryx2",
        what: "robot commands (`spherebot/<robot>/command`)",
        depth: IOX_COMMAND_BUFFER,
        per: "controller",
        when_full: "not delivered, nothing overwritten: the sender's `send` reports 0 recipients (Busy at the sender)",
    },
    Bound {
        transport: "iceoryx2",
        what: "fleet commands (`spherebot/<fleet>/fleet/command`)",
        depth: IOX_FLEET_BUFFER,
        per: "controller",
        when_full: "not delivered, nothing overwritten: the sender's `send` reports 0 recipients (Busy at the sender)",
    },
];

/// The publish/subscribe and event streams: each keeps its last `depth`
/// samples (KEEP_LAST), the oldest dropped first, unless said otherwise.
pub const STREAMS: [Bound; 6] = [
    Bound {
        transport: "iceoryx2",
        what: "robot states (`spherebot/<robot>/state`: replies and publications)",
        depth: IOX_STATE_BUFFER,
        per: "subscriber",
        when_full: "oldest dropped (safe overflow)",
    },
    Bound {
        transport: "iceoryx2",
        what: "fleet states (`spherebot/<fleet>/fleet/state`)",
        depth: IOX_FLEET_BUFFER,
        per: "subscriber",
        when_full: "oldest dropped (safe overflow)",
    },
    Bound {
        transport: "iceoryx2",
        what: "events (`…/event`: data, notifier created, dropped, dead)",
        depth: 1,
        per: "event id",
        when_full: "coalesced: a listener sees each id once until it waits again",
    },
    Bound {
        transport: "Zenoh",
        what: "state publications, at a controller (`spherebot/<robot>/state`)",
        depth: ZENOH_STATE_DEPTH,
        per: "controller",
        when_full: "oldest dropped (ring); the plant's publisher drops under congestion",
    },
    Bound {
        transport: "Zenoh",
        what: "liveliness changes, at a plant (`spherebot/<name>/alive/controller/*`)",
        depth: ZENOH_LIVELINESS_DEPTH,
        per: "robot or fleet",
        when_full: "oldest dropped (ring)",
    },
    Bound {
        transport: "Zenoh",
        what: "liveliness changes, at a controller (the plant's token)",
        depth: ZENOH_LIVELINESS_DEPTH,
        per: "controller",
        when_full: "oldest dropped (ring); the latest change is kept",
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bound_is_finite_and_non_zero() {
        for b in REQUEST_QUEUES.iter().chain(STREAMS.iter()) {
            assert!(b.depth >= 1 && b.depth <= 1024, "{b:?}");
        }
        // A full Zenoh fleet queue holds at most 8 MiB of the largest fleet command.
        let largest =
            crate::msg::FLEET_COMMAND_SIZE + crate::msg::MAX_FLEET_ROBOTS as usize * crate::msg::ROBOT_INPUT_SIZE;
        assert!(ZENOH_FLEET_QUEUE * largest <= 9 << 20);
    }
}
