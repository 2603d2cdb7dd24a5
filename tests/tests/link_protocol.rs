//! The serial link's frames (`hmpc_core::link`): every message round-trips; a corrupted CRC,
//! a bad length, garbage between frames and a frame out of order are each detected and named;
//! a frame after any of them is still received; and no byte stream makes the decoder panic or
//! invent a frame (property test).

use hmpc_core::link::{
    encode, CommandMsg, CommandSource, Decoder, Frame, Kind, LinkError, ReportMsg, Sequence,
    StateMsg, MAX_FRAME, MAX_PAYLOAD,
};
use proptest::prelude::*;

fn frame_bytes(kind: Kind, seq: u16, payload: &[u8]) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME];
    let n = encode(kind, seq, payload, &mut out).unwrap();
    out[..n].to_vec()
}

/// Every result the decoder gives for `bytes`.
fn decode_all(decoder: &mut Decoder, bytes: &[u8]) -> Vec<Result<Frame, LinkError>> {
    bytes.iter().filter_map(|b| decoder.push(*b)).collect()
}

fn state_bytes(seq: u16, index: u32) -> Vec<u8> {
    let msg = StateMsg::<16> {
        index,
        state: core::array::from_fn(|j| j as f32 * 0.25 - 1.0),
    };
    let mut payload = [0u8; StateMsg::<16>::LEN];
    msg.write(&mut payload).unwrap();
    frame_bytes(Kind::State, seq, &payload)
}

#[test]
fn messages_round_trip_through_frames() {
    let state = StateMsg::<16> {
        index: 41,
        state: core::array::from_fn(|j| (j as f32).sin()),
    };
    let command = CommandMsg::<4> {
        index: 41,
        source: CommandSource::Fallback,
        torque: [1.5, -2.25, f32::MAX, -0.0],
        control_count: 12_345,
        replan_count: 1_371_200,
        busy_count: 1_000_000,
        deadline_misses: 2,
        protocol_errors: 7,
    };
    let report = ReportMsg {
        control_periods: 80,
        deadline_misses: 0,
        fallback_steps: 1,
        protocol_errors: 4,
        rejected_samples: 3,
        plans_failed: 0,
        prepare_count: 2_924_120,
        first_plan_count: 356_400,
        period_budget: 1_250_000,
    };
    let mut buf = [0u8; MAX_PAYLOAD];
    let mut decoder = Decoder::new();
    let n = state.write(&mut buf).unwrap();
    let got = decode_all(&mut decoder, &frame_bytes(Kind::State, 9, &buf[..n]));
    let frame = got[0].clone().unwrap();
    assert_eq!((frame.kind, frame.seq), (Kind::State, 9));
    assert_eq!(StateMsg::<16>::read(frame.payload()).unwrap(), state);
    let n = command.write(&mut buf).unwrap();
    assert_eq!(n, CommandMsg::<4>::LEN);
    let got = decode_all(&mut decoder, &frame_bytes(Kind::Command, 10, &buf[..n]));
    assert_eq!(
        CommandMsg::<4>::read(got[0].as_ref().unwrap().payload()).unwrap(),
        command
    );
    let n = report.write(&mut buf).unwrap();
    let got = decode_all(&mut decoder, &frame_bytes(Kind::Report, 11, &buf[..n]));
    assert_eq!(
        ReportMsg::read(got[0].as_ref().unwrap().payload()).unwrap(),
        report
    );
    // A payload of the wrong size for its message is refused, not misread.
    assert_eq!(StateMsg::<16>::read(&buf[..10]), Err(LinkError::Payload));
    assert_eq!(
        StateMsg::<8>::read(&state_bytes(0, 0)[6..6 + 68]),
        Err(LinkError::Payload)
    );
}

#[test]
fn a_corrupted_frame_is_detected_and_the_next_one_received() {
    let mut decoder = Decoder::new();
    // One bit flipped in the payload, then in the CRC itself, then in the sequence number.
    for at in [10, StateMsg::<16>::LEN + 6, 4] {
        let mut bad = state_bytes(1, 1);
        bad[at] ^= 0x08;
        let mut stream = bad;
        stream.extend(state_bytes(2, 2));
        let got = decode_all(&mut decoder, &stream);
        assert_eq!(got.len(), 2, "byte {at}: {got:?}");
        assert_eq!(got[0], Err(LinkError::Crc), "byte {at}");
        assert_eq!(got[1].as_ref().unwrap().seq, 2);
    }
}

#[test]
fn a_corrupted_length_byte_is_detected_and_the_stream_recovers() {
    // The length byte says more or fewer bytes than the frame has: either the CRC fails or the
    // frame swallows part of the next one; the decoder hunts for a sync after it, so a frame
    // two frames later is received. (A frame that began inside the bad one is lost.)
    for flip in [0x01u8, 0x08, 0x20, 0x40] {
        let mut decoder = Decoder::new();
        let mut stream = state_bytes(1, 1);
        stream[3] ^= flip;
        stream.extend(state_bytes(2, 2));
        stream.extend(state_bytes(3, 3));
        let got = decode_all(&mut decoder, &stream);
        assert!(got.iter().any(|r| r.is_err()), "flip {flip:#x}: {got:?}");
        assert!(
            !got.iter().any(|r| matches!(r, Ok(f) if f.seq == 1)),
            "flip {flip:#x}"
        );
        assert_eq!(
            got.last().unwrap().as_ref().unwrap().seq,
            3,
            "flip {flip:#x}: {got:?}"
        );
    }
}

#[test]
fn garbage_and_bad_lengths_are_named_and_skipped() {
    let mut decoder = Decoder::new();
    let mut stream = vec![0x00, 0xFF, 0xA5, 0x13, 0x5A, 0x42];
    stream.extend(state_bytes(5, 5));
    let got = decode_all(&mut decoder, &stream);
    assert_eq!(got[0], Err(LinkError::Garbage));
    assert_eq!(got[1].as_ref().unwrap().seq, 5);
    assert_eq!(got.len(), 2);
    // A length past the largest payload ends the frame at once.
    let got = decode_all(&mut decoder, &[0xA5, 0x5A, 1, (MAX_PAYLOAD + 1) as u8]);
    assert_eq!(got, vec![Err(LinkError::Length)]);
    // An unknown kind with a good CRC.
    let mut frame = frame_bytes(Kind::End, 0, &[]);
    frame[2] = 9;
    let crc = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740).checksum(&frame[2..6]);
    frame[6..8].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(decode_all(&mut decoder, &frame), vec![Err(LinkError::Kind)]);
    // A frame cut short and followed by a whole one: the cut one swallows bytes of the next
    // and fails its CRC (or length), and the decoder finds the frame after.
    let mut stream = state_bytes(6, 6)[..20].to_vec();
    stream.extend(state_bytes(7, 7));
    stream.extend(state_bytes(8, 8));
    let got = decode_all(&mut decoder, &stream);
    assert!(got.iter().any(|r| r.is_err()), "{got:?}");
    assert_eq!(got.last().unwrap().as_ref().unwrap().seq, 8);
}

#[test]
fn frames_out_of_order_are_refused_by_the_sequence_check() {
    let mut seq = Sequence::default();
    assert_eq!(seq.accept(u16::MAX), Ok(()));
    assert_eq!(seq.accept(0), Ok(()), "wraps");
    assert_eq!(seq.accept(2), Err(LinkError::Sequence), "one dropped");
    assert_eq!(seq.accept(0), Err(LinkError::Sequence), "a repeat");
    assert_eq!(seq.accept(1), Ok(()), "the refused ones did not advance it");
    seq.resync(9);
    assert_eq!(seq.accept(10), Ok(()));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Any bytes: no panic, and every frame the decoder returns has a matching CRC (it never
    /// invents one); a good frame after the noise is always received.
    #[test]
    fn no_stream_breaks_the_decoder(noise in proptest::collection::vec(any::<u8>(), 0..400)) {
        let mut decoder = Decoder::new();
        for r in decode_all(&mut decoder, &noise).into_iter().flatten() {
            // A frame returned is one that was on the wire, byte for byte.
            let mut again = [0u8; MAX_FRAME];
            let n = encode(r.kind, r.seq, r.payload(), &mut again).unwrap();
            prop_assert!(noise.windows(n).any(|w| w == &again[..n]), "{:?}", r);
        }
        // A false sync in the noise swallows at most one largest frame (134 bytes), less than
        // two state frames: the third of three good frames always arrives.
        let mut stream = state_bytes(100, 1);
        stream.extend(state_bytes(101, 2));
        stream.extend(state_bytes(102, 3));
        let got = decode_all(&mut decoder, &stream);
        let ok: Vec<u16> = got.iter().filter_map(|r| r.as_ref().ok()).map(|f| f.seq).collect();
        prop_assert!(ok.contains(&102), "{:?}", got);
    }
}
