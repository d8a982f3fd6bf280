//! Property tests of the two decoders that take outside bytes
//! (`Command::decode`, `StateMsg::decode`) and of the server that answers
//! them: random and mutated inputs give an error or a well-formed reply,
//! never a panic.

use proptest::prelude::*;
use spherebot_bus::msg::DecodeError;
use spherebot_bus::{Command, PlantServer, StateMsg, Status, COMMAND_SIZE, STATE_SIZE};

fn valid_command() -> Command {
    let sc = spherebot_plant::Scenario::builtin("paper-fig3").expect("builtin");
    Command::reset(0, 7, &sc.params, &sc.initial, &sc.solver)
}

/// Mutations of a valid encoding: byte changes, then a truncation or an extension.
fn mutated(base: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    let n = base.len();
    (
        proptest::collection::vec((0..n, any::<u8>()), 0..16),
        prop_oneof![Just(None), (0..n).prop_map(Some)],
        proptest::collection::vec(any::<u8>(), 0..4),
    )
        .prop_map(move |(changes, cut, extra)| {
            let mut b = base.clone();
            for (i, v) in changes {
                b[i] = v;
            }
            if let Some(c) = cut {
                b.truncate(c);
            }
            b.extend(extra);
            b
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(b in proptest::collection::vec(any::<u8>(), 0..400)) {
        match Command::decode(&b) {
            Ok(c) => prop_assert_eq!(c.encode().to_vec(), b.clone()),
            Err(DecodeError::Size { got, want }) => prop_assert!(got == b.len() && want == COMMAND_SIZE && got != want),
            Err(DecodeError::Magic(_)) => prop_assert_eq!(b.len(), COMMAND_SIZE),
        }
        match StateMsg::decode(&b) {
            Ok(s) => prop_assert_eq!(s.encode().to_vec(), b.clone()),
            Err(DecodeError::Size { got, want }) => prop_assert!(got == b.len() && want == STATE_SIZE && got != want),
            Err(DecodeError::Magic(_)) => prop_assert_eq!(b.len(), STATE_SIZE),
        }
        // The server answers anything with exactly one reply.
        let mut server = PlantServer::with_session(1);
        let reply = match Command::decode(&b) {
            Ok(c) => server.handle(&c),
            Err(_) => server.malformed(&b),
        };
        prop_assert_eq!(server.replies(), 1);
        prop_assert!(Status::from_u16(reply.status).is_some());
    }

    #[test]
    fn mutated_commands_decode_or_fail_and_are_answered(b in mutated(valid_command().encode().to_vec())) {
        let mut server = PlantServer::with_session(1);
        let reply = match Command::decode(&b) {
            Ok(c) => {
                prop_assert_eq!(c.encode().to_vec(), b.clone(), "decode is the inverse of encode");
                server.handle(&c)
            }
            Err(_) => {
                let r = server.malformed(&b);
                prop_assert_eq!(r.status, Status::Malformed as u16);
                r
            }
        };
        prop_assert!(Status::from_u16(reply.status).is_some());
        prop_assert_eq!(reply.session, 1);
        // Every reply round-trips through the wire format.
        prop_assert_eq!(StateMsg::decode(&reply.encode()), Ok(reply));
    }

    #[test]
    fn mutated_states_decode_or_fail(b in mutated(StateMsg { seq: 3, time: 0.5, ..Default::default() }.encode().to_vec())) {
        match StateMsg::decode(&b) {
            Ok(s) => prop_assert_eq!(s.encode().to_vec(), b),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}
