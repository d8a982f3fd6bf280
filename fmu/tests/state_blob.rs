//! Property tests of the serialized FMU state decoder, which takes bytes from
//! outside (fmi2DeSerializeFMUstate): random and mutated inputs give an
//! error, never a panic. Valid blobs round-trip.

use proptest::prelude::*;
use spherebot_fmu::instance::{Core, Mode};
use spherebot_fmu::state_bytes::{from_bytes, to_bytes, StateError, MAGIC, VERSION};
use spherebot_plant::{InitialConditions, Inputs, Params, Plant, SolverSettings};

/// A state without a plant (before initialisation) and one with a plant that has stepped.
fn blobs() -> [Vec<u8>; 2] {
    let bare = to_bytes(&Core::default());
    let initial = InitialConditions { lean0: 0.3, ..Default::default() };
    let mut plant = Plant::new(Params::default(), initial, SolverSettings::default()).unwrap();
    plant.step(0.05, Inputs::new(1.0, 0.1)).unwrap();
    let core = Core {
        mode: Mode::StepComplete,
        time: 0.05,
        inputs: Inputs::new(1.0, 0.1),
        initial,
        plant: Some(plant),
        ..Core::default()
    };
    [bare, to_bytes(&core)]
}

/// Rewrite the length field and the CRC-32 trailer so that a mutated blob
/// passes the checksum and reaches the field decoder.
fn reseal(mut b: Vec<u8>) -> Vec<u8> {
    if b.len() < 24 {
        return b;
    }
    let n = b.len() as u32;
    b[8..12].copy_from_slice(&n.to_le_bytes());
    let body = b.len() - 4;
    let crc = crc32fast::hash(&b[..body]);
    b[body..].copy_from_slice(&crc.to_le_bytes());
    b
}

#[derive(Debug, Clone)]
enum Edit {
    Flip(usize, u8),
    Set(usize, u8),
    Insert(usize, u8),
    Remove(usize),
    Truncate(usize),
    SetF64(usize, f64),
}

fn edit() -> impl Strategy<Value = Edit> {
    let any_f64 = prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-0.0),
        Just(1e300),
        Just(f64::MIN_POSITIVE),
        any::<f64>()
    ];
    prop_oneof![
        (any::<usize>(), 1..=255u8).prop_map(|(i, x)| Edit::Flip(i, x)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, x)| Edit::Set(i, x)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, x)| Edit::Insert(i, x)),
        any::<usize>().prop_map(Edit::Remove),
        any::<usize>().prop_map(Edit::Truncate),
        (any::<usize>(), any_f64).prop_map(|(i, x)| Edit::SetF64(i, x)),
    ]
}

fn apply(b: &mut Vec<u8>, e: &Edit) {
    if b.is_empty() {
        return;
    }
    let at = |i: usize, len: usize| i % len;
    match *e {
        Edit::Flip(i, x) => {
            let i = at(i, b.len());
            b[i] ^= x;
        }
        Edit::Set(i, x) => {
            let i = at(i, b.len());
            b[i] = x;
        }
        Edit::Insert(i, x) => {
            let i = at(i, b.len() + 1);
            b.insert(i, x);
        }
        Edit::Remove(i) => {
            let i = at(i, b.len());
            b.remove(i);
        }
        Edit::Truncate(i) => b.truncate(at(i, b.len())),
        Edit::SetF64(i, x) => {
            if b.len() >= 8 {
                let i = at(i, b.len() - 7);
                b[i..i + 8].copy_from_slice(&x.to_le_bytes());
            }
        }
    }
}

#[test]
fn valid_blobs_round_trip() {
    for b in blobs() {
        let core = from_bytes(&b).expect("a blob this build wrote");
        assert_eq!(to_bytes(&core), b);
    }
}

#[test]
fn every_single_byte_change_is_refused() {
    // Guards a regression: without a checksum most single-byte flips were accepted.
    for good in blobs() {
        for i in 0..good.len() {
            for x in 1..=255u8 {
                let mut bad = good.clone();
                bad[i] ^= x;
                assert!(from_bytes(&bad).is_err(), "byte {i} ^ {x:#04x} of {} accepted", good.len());
            }
        }
    }
}

#[test]
fn a_corrupted_blob_says_so() {
    let [_, mut b] = blobs();
    let mid = b.len() / 2;
    b[mid] ^= 1;
    assert!(matches!(from_bytes(&b), Err(StateError::Checksum { .. })));
    let mut v = blobs()[0].clone();
    v[4..8].copy_from_slice(&(VERSION + 1).to_le_bytes());
    assert_eq!(from_bytes(&v).unwrap_err(), StateError::Version(VERSION + 1));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_are_refused(b in proptest::collection::vec(any::<u8>(), 0..700)) {
        prop_assert!(from_bytes(&b).is_err());
    }

    #[test]
    fn random_bytes_with_a_valid_header_are_refused(tail in proptest::collection::vec(any::<u8>(), 0..700)) {
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&VERSION.to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&tail);
        // Sealed: the length and the checksum are right, so the field decoder sees the noise.
        prop_assert!(from_bytes(&reseal(b)).is_err());
    }

    #[test]
    fn mutated_blobs_are_refused(which in 0..2usize, edits in proptest::collection::vec(edit(), 1..6)) {
        let good = blobs()[which].clone();
        let mut b = good.clone();
        for e in &edits {
            apply(&mut b, e);
        }
        if b != good {
            prop_assert!(from_bytes(&b).is_err());
        }
    }

    #[test]
    fn mutated_and_resealed_blobs_never_panic(which in 0..2usize, edits in proptest::collection::vec(edit(), 1..6)) {
        // Past the checksum every field is still checked: an error or a state that
        // serializes again, never a panic.
        let mut b = blobs()[which].clone();
        for e in &edits {
            apply(&mut b, e);
        }
        let b = reseal(b);
        if let Ok(core) = from_bytes(&b) {
            let again = to_bytes(&core);
            prop_assert!(from_bytes(&again).is_ok());
        }
    }
}
