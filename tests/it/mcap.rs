//! The log path: record, replay, import, and logs that are cut, damaged or wrong.

use crate::fixtures::{csv_of, drawn, import_code, metadata, scratch, wirecal};
use nalgebra::DVector;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;
use wirecal::identify::Estimator;
use wirecal::identify::calibrate;
use wirecal::log::import;
use wirecal::log::{
    self, Origin, Recorder, SampleRecord, WindowOptions, record_model_run, schema_for, topic,
};
use wirecal::model::Model;
use wirecal::model::poses::{self, Pose};
use wirecal::study::pipeline;

pub(crate) struct Run {
    pub(crate) bytes: Vec<u8>,
    model: Model,
    x: DVector<f64>,
    poses: Vec<Pose>,
    readings: Vec<f64>,
}

/// A model-generated run: `n` poses, moves and dwells of `move_s` and `dwell_s`.
pub(crate) fn model_run(n: usize, move_s: f64, dwell_s: f64, seed: u64) -> Run {
    let mut rec = Recorder::new(
        Cursor::new(Vec::new()),
        &metadata(Origin::Bench, 100.0),
        true,
    )
    .unwrap();
    let model = rec.model().clone();
    let (x, set, _) = drawn(&model, seed, n, seed);
    rec.truth_params(&x).unwrap();
    let readings = record_model_run(
        &mut rec,
        &x,
        &model.rig().home,
        &set,
        (move_s, dwell_s, 100.0),
    )
    .unwrap();
    Run {
        bytes: rec.finish().unwrap().into_inner(),
        model,
        x,
        poses: set,
        readings,
    }
}

pub(crate) fn read(bytes: &[u8]) -> wirecal::Result<log::Replay> {
    Ok(log::windows(
        log::read_log(bytes, Path::new("test.mcap"))?,
        &WindowOptions::default(),
    ))
}

/// End offsets of the chunks; chunk 0 holds the metadata, chunk k ≥ 1 pose k − 1.
pub(crate) fn chunk_ends(bytes: &[u8]) -> Vec<u64> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let mut ends: Vec<u64> = summary
        .chunk_indexes
        .iter()
        .map(|c| c.chunk_start_offset + c.chunk_length)
        .collect();
    ends.sort();
    ends
}

#[test]
fn replay_reproduces_direct_identification_to_the_bit() {
    let run = model_run(102, 0.5, 0.5, 3);
    let r = read(&run.bytes).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    assert_eq!(r.poses.len(), 102);
    for (a, b) in r.poses.iter().zip(&run.poses) {
        for j in 0..6 {
            assert_eq!(a[j].to_bits(), b[j].to_bits());
        }
    }
    for (a, b) in r.readings.iter().zip(&run.readings) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    // The run's own identification, straight from its poses and readings,
    // against the replay's, with both estimators.
    let model = &run.model;
    let scenario = wirecal::study::replay::scenario_of(&r.log, Path::new("test.mcap")).unwrap();
    let estimators = [Estimator::NewtonRaphson, Estimator::IteratedEkf];
    let mut spec = pipeline::calibration_spec(&scenario, model, run.poses.len());
    spec.estimators = estimators.to_vec();
    let direct =
        calibrate::calibrate(model, &run.poses, &run.readings, &spec, Some(&run.x)).unwrap();
    let replayed = wirecal::study::replay::calibrate_replay(&r, &scenario, &estimators).unwrap();
    assert_eq!(replayed.splits.len(), direct.len());
    for (a, b) in direct.iter().zip(&replayed.splits) {
        assert_eq!(a.runs.len(), 2);
        for (x, y) in a.runs.iter().zip(&b.runs) {
            assert_eq!(x.estimate.subset, y.estimate.subset);
            for (p, q) in x.estimate.params.iter().zip(y.estimate.params.iter()) {
                assert_eq!(p.to_bits(), q.to_bits());
            }
            for (p, q) in x.estimate.std_dev.iter().zip(y.estimate.std_dev.iter()) {
                assert_eq!(p.to_bits(), q.to_bits());
            }
        }
        // Every reported figure, printed exactly (shortest round-trip floats).
        assert_eq!(
            serde_json::to_string(a).unwrap(),
            serde_json::to_string(b).unwrap()
        );
    }
    // Noise-free readings of the truth: the fit is exact.
    let nr = &replayed.splits[0].runs[0];
    assert!(
        nr.calibration.rms < 1e-12,
        "E_T after {}",
        nr.calibration.rms
    );
    assert!(nr.truth.is_some());
    assert_eq!(r.log.truth.as_ref().unwrap(), &run.x);
}

#[test]
fn same_inputs_give_the_same_bytes() {
    let a = model_run(5, 0.3, 0.3, 7);
    let b = model_run(5, 0.3, 0.3, 7);
    assert_eq!(a.bytes, b.bytes);
    let c = model_run(5, 0.3, 0.3, 8);
    assert_ne!(a.bytes, c.bytes);
}

#[test]
fn the_summary_counts_match_the_messages_and_chunks_end_at_dwells() {
    let run = model_run(4, 0.3, 0.3, 1);
    let summary = mcap::Summary::read(&run.bytes).unwrap().unwrap();
    let stats = summary.stats.unwrap();
    let mut counted: BTreeMap<String, u64> = BTreeMap::new();
    for m in mcap::MessageStream::new(&run.bytes).unwrap() {
        let m = m.unwrap();
        serde_json::from_slice::<serde_json::Value>(&m.data).unwrap();
        *counted.entry(m.channel.topic.clone()).or_insert(0) += 1;
    }
    for (id, n) in &stats.channel_message_counts {
        assert_eq!(counted[&summary.channels[id].topic], *n);
    }
    // 29 move + 30 dwell samples per pose, 8 messages each with truth, plus markers.
    assert_eq!(counted[topic::JOINT_ENCODER], 4 * 59);
    assert_eq!(counted[topic::POSE_MARKER], 8);
    assert_eq!(counted[topic::METADATA], 1);
    assert_eq!(counted[topic::TRUTH_PARAMS], 1);
    assert_eq!(summary.chunk_indexes.len(), 5);
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "zstd");
    }
    for (_, s) in summary.schemas.iter() {
        assert_eq!(s.encoding, "jsonschema");
        let v: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
        assert_eq!(v["title"], s.name.as_str());
    }
    let names: Vec<&str> = summary.schemas.values().map(|s| s.name.as_str()).collect();
    assert!(names.contains(&"foxglove.FrameTransforms"));
    assert!(names.contains(&"foxglove.SceneUpdate"));
}

#[test]
fn a_cut_log_yields_every_pose_recorded_whole_before_the_cut() {
    let run = model_run(12, 0.3, 0.3, 2);
    let ends = chunk_ends(&run.bytes);
    assert_eq!(ends.len(), 13);
    let mut rng = StdRng::seed_from_u64(11);
    let mut cuts: Vec<usize> = (0..300)
        .map(|_| rng.random_range(0..run.bytes.len()))
        .collect();
    for &e in &ends {
        cuts.extend([e as usize - 1, e as usize, e as usize + 1]);
    }
    cuts.extend([0, 1, 8, run.bytes.len() - 1]);
    for cut in cuts {
        let expected = ends[1..].iter().filter(|&&e| e as usize <= cut).count();
        match read(&run.bytes[..cut]) {
            Ok(r) => {
                assert!(
                    cut >= ends[0] as usize,
                    "cut {cut} inside the metadata chunk read Ok"
                );
                assert_eq!(
                    r.poses.len(),
                    expected,
                    "cut at byte {cut}: {:?}",
                    r.warnings
                );
                assert!(!r.warnings.is_empty(), "cut at {cut} gave no warning");
            }
            Err(e) => {
                assert!(cut < ends[0] as usize, "cut {cut}: {e}");
                let expected = if cut == 0 { "empty" } else { "/run/metadata" };
                assert!(e.to_string().contains(expected), "{e}");
                assert_eq!(e.kind(), wirecal::ErrorKind::Log, "{e}");
            }
        }
    }
}

#[test]
fn what_is_not_an_mcap_log_says_so_and_a_cut_magic_says_where() {
    let run = model_run(2, 0.3, 0.3, 1);
    let err = |b: &[u8]| read(b).map(|_| ()).expect_err("an error").to_string();
    let e = err(&[]);
    assert!(e.contains("the file is empty"), "{e}");
    // Another format, and a log with its magic missing.
    for bad in [&b"PK\x03\x04 a zip, not a log"[..], &run.bytes[8..]] {
        let e = err(bad);
        assert!(
            e.contains("byte 0") && e.contains("not an MCAP file"),
            "{e}"
        );
    }
    // Cut inside the magic: why there is no metadata comes with the error.
    let e = err(&run.bytes[..3]);
    assert!(
        e.contains("no run metadata") && e.contains("the file ends at byte 3"),
        "{e}"
    );
}

#[test]
fn two_logs_in_one_file_read_the_first_and_say_the_rest_was_not_read() {
    let (a, b) = (model_run(3, 0.3, 0.3, 1), model_run(2, 0.3, 0.3, 2));
    let whole = read(&a.bytes).unwrap();
    assert!(whole.warnings.is_empty(), "{:?}", whole.warnings);
    let both = [a.bytes.clone(), b.bytes.clone()].concat();
    let r = read(&both).unwrap();
    assert_eq!(r.poses, whole.poses);
    let said = format!(
        "the log ends at byte {}, but the file goes on for {} more bytes",
        a.bytes.len(),
        b.bytes.len()
    );
    assert!(
        r.warnings.iter().any(|w| w.contains(&said)),
        "{:?}",
        r.warnings
    );
}

#[test]
fn flipped_bytes_give_a_crc_error_or_a_named_warning_and_never_a_panic() {
    let run = model_run(12, 0.3, 0.3, 4);
    let ends = chunk_ends(&run.bytes);
    let full = read(&run.bytes).unwrap().poses.len();
    assert_eq!(full, 12);
    let mut rng = StdRng::seed_from_u64(5);
    let mut crc_warnings = 0;
    for _ in 0..200 {
        let mut b = run.bytes.clone();
        let at = rng.random_range(0..b.len());
        b[at] ^= 1 << rng.random_range(0..8u32);
        let before = ends[1..].iter().filter(|&&e| e as usize <= at).count();
        match read(&b) {
            Ok(r) => {
                let n = r.poses.len();
                assert!(n >= before && n <= full, "flip at {at}: {n} poses");
                if n < full {
                    assert!(
                        !r.warnings.is_empty(),
                        "flip at {at} lost poses silently: {n} of {full}"
                    );
                }
                if r.warnings.iter().any(|w| w.to_lowercase().contains("crc")) {
                    crc_warnings += 1;
                }
            }
            Err(e) => assert!(at < ends[0] as usize, "flip at {at}: {e}"),
        }
    }
    assert!(crc_warnings > 50, "only {crc_warnings} CRC warnings");
    // A flip in the middle of pose 2's chunk: the chunk is skipped by its CRC and
    // reading resumes at the next indexed chunk, so only pose 2 is lost.
    let summary = mcap::Summary::read(&run.bytes).unwrap().unwrap();
    let mut idx = summary.chunk_indexes.clone();
    idx.sort_by_key(|c| c.chunk_start_offset);
    let c = &idx[3];
    let mut b = run.bytes.clone();
    b[(c.chunk_start_offset + c.chunk_length / 2) as usize] ^= 0x10;
    let r = read(&b).unwrap();
    let whole = read(&run.bytes).unwrap();
    let mut kept = whole.poses.clone();
    kept.remove(2);
    assert_eq!(r.poses, kept, "{:?}", r.warnings);
    let said = format!(
        "chunk 4 of 13 (bytes {}–{}, log time {:.3}–{:.3} s) is damaged: ",
        c.chunk_start_offset,
        c.chunk_start_offset + c.chunk_length,
        c.message_start_time as f64 * 1e-9,
        c.message_end_time as f64 * 1e-9
    );
    assert!(
        r.warnings.iter().any(
            |w| w.starts_with(&said) && w.contains("reading resumed at the next indexed chunk")
        ),
        "{:?}",
        r.warnings
    );
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("pose 2 of the run (from 0), by the logger's markers")),
        "{:?}",
        r.warnings
    );
    // Damage is not a cut.
    assert!(
        !r.warnings.iter().any(|w| w.contains("cut short")),
        "{:?}",
        r.warnings
    );
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("the summary counts") && w.contains("/wire/length")),
        "{:?}",
        r.warnings
    );
    // A flipped chunk opcode (found by the random flips): the index says a
    // chunk is there, so it is damage; with the summary damaged too, the
    // record of no known opcode is named, not skipped in silence.
    let mut b = run.bytes.clone();
    b[c.chunk_start_offset as usize] ^= 0x10;
    let r = read(&b).unwrap();
    assert_eq!(r.poses, kept, "{:?}", r.warnings);
    assert!(
        r.warnings.iter().any(|w| w.starts_with(&said)
            && w.contains("a record (opcode 0x16) of length")
            && w.contains("is where the summary's chunk index puts a chunk record")),
        "{:?}",
        r.warnings
    );
    let summary_start =
        u64::from_le_bytes(b[b.len() - 8 - 20..b.len() - 8 - 12].try_into().unwrap()) as usize;
    b[summary_start + 20] ^= 0x01;
    let r = read(&b).unwrap();
    assert_eq!(r.poses.len(), 11, "{:?}", r.warnings);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.starts_with("skipped 1 records of opcode 0x16, which MCAP does not define")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn a_replay_that_fails_on_a_cut_log_names_the_file_and_the_cut() {
    let run = model_run(3, 0.3, 0.3, 6);
    let summary = mcap::Summary::read(&run.bytes).unwrap().unwrap();
    let mut starts: Vec<u64> = summary
        .chunk_indexes
        .iter()
        .map(|c| c.chunk_start_offset)
        .collect();
    starts.sort();
    let ends = chunk_ends(&run.bytes);
    // Cut inside the first pose's chunk: the metadata reads, no pose does.
    let cut = (starts[1] + ends[1]) as usize / 2;
    let r = read(&run.bytes[..cut]).unwrap();
    assert!(r.poses.is_empty());
    let scenario = wirecal::study::replay::scenario_of(&r.log, Path::new("test.mcap")).unwrap();
    let e = wirecal::study::replay::calibrate_replay(&r, &scenario, &[Estimator::NewtonRaphson])
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("test.mcap: no stationary window was found")
            && e.contains(&format!(
                "the file ends at byte {cut} inside a chunk record (opcode 0x06) that starts at byte {}: it was cut short",
                starts[1]
            )),
        "{e}"
    );
}

/// A hand-written log: metadata, then the given (topic, schema) channels and messages.
fn raw_log(channels: &[(&str, &str)], messages: &[(usize, u64, String)]) -> Vec<u8> {
    raw_log_with(&metadata(Origin::Import, 100.0), channels, messages)
}

/// [`raw_log`] with the metadata `meta` (an edited log's).
pub(crate) fn raw_log_with(
    meta: &log::RunMetadata,
    channels: &[(&str, &str)],
    messages: &[(usize, u64, String)],
) -> Vec<u8> {
    let mut w = mcap::Writer::with_options(
        Cursor::new(Vec::new()),
        mcap::WriteOptions::new().compression(Some(mcap::Compression::Zstd)),
    )
    .unwrap();
    let none = BTreeMap::new();
    let mut ids = Vec::new();
    let all: Vec<(&str, &str)> = std::iter::once((topic::METADATA, "wirecal.RunMetadata"))
        .chain(channels.iter().copied())
        .collect();
    for (t, s) in &all {
        let sid = w
            .add_schema(s, "jsonschema", schema_for(s).as_bytes())
            .unwrap();
        ids.push(w.add_channel(sid, t, "json", &none).unwrap());
    }
    let m = serde_json::to_vec(meta).unwrap();
    let h = |channel_id, sequence, log_time| mcap::records::MessageHeader {
        channel_id,
        sequence,
        log_time,
        publish_time: log_time,
    };
    w.write_to_known_channel(&h(ids[0], 1, 0), &m).unwrap();
    let mut seq = vec![0u32; ids.len()];
    for (c, t, data) in messages {
        seq[c + 1] += 1;
        w.write_to_known_channel(&h(ids[c + 1], seq[c + 1], *t), data.as_bytes())
            .unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn joint(q: &Pose) -> String {
    serde_json::to_string(&log::JointState {
        t_s: 0.0,
        position_rad: q.to_vec(),
    })
    .unwrap()
}

pub(crate) fn lengths(r: &[f64]) -> String {
    serde_json::to_string(&log::WireLength {
        t_s: 0.0,
        length_m: r.iter().map(|v| v.is_finite().then_some(*v)).collect(),
    })
    .unwrap()
}

#[test]
fn missing_channels_and_wrong_schemas_are_named() {
    let q = Pose::from([0.1; 6]);
    let only_joints = raw_log(
        &[(topic::JOINT_ENCODER, "wirecal.JointState")],
        &[(0, 1, joint(&q))],
    );
    let e = read(&only_joints).unwrap_err().to_string();
    assert!(
        e.contains("channel /wire/length") && e.contains("no such channel"),
        "{e}"
    );
    let wrong = raw_log(
        &[
            (topic::JOINT_ENCODER, "wirecal.WireLength"),
            (topic::WIRE_LENGTH, "wirecal.WireLength"),
        ],
        &[],
    );
    let e = read(&wrong).unwrap_err().to_string();
    assert!(
        e.contains("channel /joint/encoder")
            && e.contains("expected schema `wirecal.JointState`")
            && e.contains("found schema `wirecal.WireLength`"),
        "{e}"
    );
    let no_metadata = {
        let mut w = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
        w.finish().unwrap();
        w.into_inner().into_inner()
    };
    let e = read(&no_metadata).unwrap_err().to_string();
    assert!(e.contains("no run metadata"), "{e}");
    let e = read(b"not an mcap file at all").unwrap_err().to_string();
    assert!(e.contains("not an MCAP file"), "{e}");
}

/// Hand-written messages: (channel index after the metadata, log time ns, JSON).
pub(crate) type Messages = Vec<(usize, u64, String)>;

/// Messages for two dwells of 20 samples at 100 Hz with a move between.
pub(crate) fn two_dwells(model: &Model) -> (Messages, [Pose; 2], [Vec<f64>; 2]) {
    let x = model.nominal_params();
    let qa = Pose::from([0.1, -0.2, 0.1, 0.3, 0.4, 0.2]);
    let qb = Pose::from([0.3, -0.1, 0.0, 0.2, 0.5, -0.2]);
    let ra = wirecal::kinematics::readings(model, &x, &qa);
    let rb = wirecal::kinematics::readings(model, &x, &qb);
    let mut msgs = Vec::new();
    let mut t = 0u64;
    let mut push = |q: &Pose, r: &[f64], msgs: &mut Messages| {
        msgs.push((0, t, joint(q)));
        msgs.push((1, t, lengths(r)));
        t += 10_000_000;
    };
    for _ in 0..20 {
        push(&qa, &ra, &mut msgs);
    }
    for k in 1..10 {
        let u = k as f64 / 10.0;
        let q = Pose::from_fn(6, |j| qa[j] + (qb[j] - qa[j]) * u);
        push(&q, &wirecal::kinematics::readings(model, &x, &q), &mut msgs);
    }
    for _ in 0..20 {
        push(&qb, &rb, &mut msgs);
    }
    (msgs, [qa, qb], [ra, rb])
}

pub(crate) const DATA: &[(&str, &str)] = &[
    (topic::JOINT_ENCODER, "wirecal.JointState"),
    (topic::WIRE_LENGTH, "wirecal.WireLength"),
];

#[test]
fn out_of_order_messages_are_reordered_with_a_warning() {
    let model = metadata(Origin::Import, 100.0)
        .model(Path::new("m"))
        .unwrap();
    let (mut msgs, q, r) = two_dwells(&model);
    let in_order = read(&raw_log(DATA, &msgs)).unwrap();
    assert!(in_order.warnings.is_empty(), "{:?}", in_order.warnings);
    msgs[10..30].reverse();
    let shuffled = read(&raw_log(DATA, &msgs)).unwrap();
    assert!(
        shuffled
            .warnings
            .iter()
            .any(|w| w.contains("out of time order") && w.contains(topic::JOINT_ENCODER)),
        "{:?}",
        shuffled.warnings
    );
    assert_eq!(shuffled.poses, vec![q[0], q[1]]);
    assert_eq!(shuffled.readings, [r[0].clone(), r[1].clone()].concat());
}

#[test]
fn nan_readings_are_skipped_by_name() {
    let model = metadata(Origin::Import, 100.0)
        .model(Path::new("m"))
        .unwrap();
    let (mut msgs, q, r) = two_dwells(&model);
    // Three NaN samples in the first dwell; every sample of the second.
    for k in [3, 5, 7] {
        msgs[2 * k + 1].2 = lengths(&[f64::NAN, 0.1, 0.1, 0.1, 0.1, 0.1]);
    }
    for k in 29..49 {
        msgs[2 * k + 1].2 = lengths(&[0.1, 0.1, f64::NAN, 0.1, 0.1, 0.1]);
    }
    let rep = read(&raw_log(DATA, &msgs)).unwrap();
    assert!(
        rep.warnings
            .iter()
            .any(|w| w.contains("skipped 23 samples with a NaN")),
        "{:?}",
        rep.warnings
    );
    assert_eq!(rep.poses, vec![q[0]]);
    assert_eq!(rep.windows[0].samples, 15);
    assert_eq!(rep.readings, r[0]);
    // Garbage JSON on a data channel is skipped and named too.
    msgs[1].2 = "{not json".into();
    let rep = read(&raw_log(DATA, &msgs)).unwrap();
    assert!(
        rep.warnings
            .iter()
            .any(|w| w.contains("unreadable messages on /wire/length")),
        "{:?}",
        rep.warnings
    );
}

/// A bench log of three dwells of 10 samples at 100 Hz, the logger marking
/// the poses `unmeasured` picks as not measured ("wire S3 touches link 4"):
/// the log's bytes and its poses.
fn three_dwells(unmeasured: impl Fn(usize) -> bool) -> (Vec<u8>, Vec<Pose>) {
    let mut rec = Recorder::new(
        Cursor::new(Vec::new()),
        &metadata(Origin::Bench, 100.0),
        false,
    )
    .unwrap();
    let model = rec.model().clone();
    let x = model.nominal_params();
    let set = poses::uniform(&model.rig().workspace, 3, 9);
    let mut t = 0.0;
    for (i, q) in set.iter().enumerate() {
        rec.dwell_start(i, t).unwrap();
        let r = wirecal::kinematics::readings(&model, &x, q);
        let c: Vec<i64> = r.iter().map(|v| (v * 1e6) as i64).collect();
        for _ in 0..10 {
            rec.sample(&SampleRecord {
                t,
                q_command: q,
                q_encoder: q,
                counts: &c,
                readings: &r,
                truth: None,
            })
            .unwrap();
            t += 0.01;
        }
        let why = ["wire S3 touches link 4".to_string()];
        rec.dwell_end(i, t - 0.01, unmeasured(i).then_some(&why[..]))
            .unwrap();
    }
    (rec.finish().unwrap().into_inner(), set)
}

#[test]
fn dwells_marked_unmeasurable_are_left_out() {
    let (bytes, set) = three_dwells(|i| i == 1);
    let r = read(&bytes).unwrap();
    assert_eq!(r.poses, vec![set[0], set[2]]);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("pose 1") && w.contains("wire S3 touches link 4")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn a_log_whose_every_dwell_is_marked_unmeasurable_is_refused_saying_so() {
    let dir = scratch("all-unmeasurable");
    let log = dir.join("log.mcap");
    std::fs::write(&log, three_dwells(|_| true).0).unwrap();
    let out = dir.join("out");
    let (code, _, said) = crate::fixtures::wirecal_code(&[
        "replay",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 4, "{said}");
    assert!(
        said.contains("marked every dwell it ended (3) as not measured")
            && said.contains("wire S3 touches link 4"),
        "{said}"
    );
    assert!(!out.exists(), "a refused replay wrote {}", out.display());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_imported_csv_replays_like_a_simulated_log_without_truth() {
    let dir = scratch("import");
    let model = metadata(Origin::Import, 100.0)
        .model(Path::new("m"))
        .unwrap();
    let (x, set, _) = drawn(&model, 5, 40, 5);
    let res = 2e-5;
    let csv = dir.join("data.csv");
    std::fs::write(&csv, csv_of(&model, &x, &set, res)).unwrap();
    let log = dir.join("log.mcap");
    let s = import::import_command(&csv, "doghi", "isotropic", None, res, &log).unwrap();
    assert_eq!(s.windows, 40);
    assert_eq!(s.rows, 40 * 69);
    let bytes = std::fs::read(&log).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let topics: Vec<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    assert!(
        !topics.iter().any(|t| t.starts_with("/truth")),
        "{topics:?}"
    );
    assert!(topics.contains(&topic::TF) && topics.contains(&topic::WIRE_COUNTS));
    // One chunk for the metadata, one per stationary window.
    assert_eq!(summary.chunk_indexes.len(), 41);
    let out = dir.join("report");
    let (report, info) =
        wirecal::study::replay::replay_command(&log, Estimator::NewtonRaphson, &out).unwrap();
    assert_eq!(info.windows.len(), 40);
    assert_eq!(report.poses, 40);
    assert!(!report.truth_known);
    assert!(info.warnings.is_empty(), "{:?}", info.warnings);
    let sp = &report.splits[0];
    // Quantised to 20 µm: the fit leaves the rounding, about res/√12.
    assert!(
        sp.runs[0].calibration.rms < res,
        "E_T {}",
        sp.runs[0].calibration.rms
    );
    // Measured 1239×: at least half of it.
    assert!(
        sp.before_calibration.rms > 600.0 * sp.runs[0].calibration.rms,
        "{} vs {}",
        sp.before_calibration.rms,
        sp.runs[0].calibration.rms
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("replay.json")).unwrap()).unwrap();
    assert_eq!(json["windows"].as_array().unwrap().len(), 40);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["source"], "log");
    assert!(out.join("report.md").exists());
    let e = "kalman".parse::<Estimator>().unwrap_err().to_string();
    assert!(e.contains("expected nr"), "{e}");
    let ekf = "ekf".parse::<Estimator>().unwrap();
    let (report, _) = wirecal::study::replay::replay_command(&log, ekf, &out).unwrap();
    assert_eq!(report.splits[0].runs[0].method, Estimator::IteratedEkf);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_csv_rows_name_the_line_the_column_and_what_was_expected() {
    let f = Path::new("data.csv");
    let head = "t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2\n";
    let ok = "0.0,1,2,3,4,5,6,10,20\n";
    let cases = [
        (
            format!("{head}{ok}0.01,1,2,x,4,5,6,10,20\n"),
            "data.csv: line 3, column 4 (q3_deg): expected a finite joint angle in deg, found `x`",
        ),
        (
            format!("{head}{ok}0.01,1,2,3,4,5,6,10,2.5\n"),
            "data.csv: line 3, column 9 (c2): expected an integer count, found `2.5`",
        ),
        (
            format!("{head}{ok}0.0,1,2,3,4,5,6,10,20\n"),
            "data.csv: line 3, column 1 (t_s): expected a time after the previous row's 0 s, found 0",
        ),
        (
            format!("{head}{ok}0.01,1,2,3\n"),
            "data.csv: line 3: expected 9 comma-separated fields, found 4",
        ),
        (
            format!("t_s,q1_deg,q2_rad,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2\n{ok}"),
            "data.csv: line 1, column 3: expected header column `q2_deg`, found `q2_rad`",
        ),
        (
            format!("{head}0.0,1,2,3,4,5,NaN,10,20\n"),
            "data.csv: line 2, column 7 (q6_deg): expected a finite joint angle in deg, found `NaN`",
        ),
        (
            "# only a comment\n".to_string(),
            "data.csv: line 1: the file is empty",
        ),
    ];
    for (text, want) in cases {
        let e = import::parse_csv(f, &text, &crate::fixtures::robot(), 2)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(want), "got: {e}\nwanted: {want}");
    }
    let rad =
        "t_s,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,c1,c2\n0.5,0.1,0.2,0.3,0.4,0.5,0.6,-3,4\n";
    let rows = import::parse_csv(f, rad, &crate::fixtures::robot(), 2).unwrap();
    assert_eq!(rows[0].q, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
    assert_eq!(rows[0].counts, vec![-3, 4]);
}

#[test]
fn the_cli_imports_and_replays() {
    let dir = scratch("cli-import");
    let model = metadata(Origin::Import, 100.0)
        .model(Path::new("m"))
        .unwrap();
    let (x, set, _) = drawn(&model, 6, 30, 6);
    let csv = dir.join("data.csv");
    std::fs::write(&csv, csv_of(&model, &x, &set, 1e-5)).unwrap();
    let log = dir.join("log.mcap");
    let log_arg = log.to_str().unwrap();
    let (c, stdout, stderr) = import_code(&csv, "isotropic", &["--resolution", "1e-5"], &log);
    assert_eq!(c, 0, "{stderr}");
    assert!(stdout.contains("30 stationary windows"), "{stdout}");
    let out = dir.join("out");
    let (ok, _, stderr) = wirecal(&["replay", log_arg, "--out", out.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("30 poses from 2070 samples"), "{stderr}");
    assert!(out.join("report.json").exists() && out.join("report.md").exists());
    std::fs::write(&csv, "t_s,q1_deg\n").unwrap();
    let (c, _, stderr) = import_code(&csv, "portal", &["--resolution", "1e-5"], &log);
    assert_ne!(c, 0);
    assert!(
        stderr.contains(
            "data.csv: line 1, column 3: expected header column `q2_deg`, found `<nothing>`"
        ),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A `wirecal run`'s log (in `dir`, beside its report) with 100 bytes flipped
/// in a middle chunk keeps every pose of the intact chunks: the poses the run
/// measured (its report: the visits less the infeasible ones) but the damaged
/// chunk's, to the bit. Called by `mcap_bench`'s run test, on its run.
pub(crate) fn a_damaged_middle_chunk_loses_only_its_pose(dir: &Path) {
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let infeasible: Vec<u64> = report["infeasible"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["pose"].as_u64().unwrap())
        .collect();
    // The run visited poses 0..12; each measured one is a window, in order.
    let measured: Vec<u64> = (0..12).filter(|p| !infeasible.contains(p)).collect();
    assert_eq!(report["poses"].as_u64().unwrap() as usize, measured.len());
    let bytes = std::fs::read(dir.join("log.mcap")).unwrap();
    let whole = read(&bytes).unwrap();
    assert_eq!(whole.poses.len(), measured.len(), "{:?}", whole.warnings);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut idx = summary.chunk_indexes.clone();
    idx.sort_by_key(|c| c.chunk_start_offset);
    // Chunk 0 holds the run's start, chunk k + 1 the visit of pose k.
    assert_eq!(idx.len(), 13);
    let lost = *measured.get(measured.len() / 2).unwrap();
    let c = &idx[lost as usize + 1];
    let mut b = bytes.clone();
    let mid = (c.chunk_start_offset + c.chunk_length / 2) as usize;
    for byte in &mut b[mid - 50..mid + 50] {
        *byte ^= 0x5a;
    }
    let r = read(&b).unwrap();
    let kept: Vec<_> = measured
        .iter()
        .zip(&whole.poses)
        .filter(|(p, _)| **p != lost)
        .map(|(_, q)| *q)
        .collect();
    assert_eq!(r.poses, kept, "{:?}", r.warnings);
    let n = whole.log.model.n_sensors();
    let kept_readings: Vec<f64> = measured
        .iter()
        .zip(whole.readings.chunks(n))
        .filter(|(p, _)| **p != lost)
        .flat_map(|(_, r)| r.iter().copied())
        .collect();
    // A window that ran up to the lost chunk ends at the gap, where its last
    // sample counts as an edge and is left out: with the samples' white
    // noise its mean moves by a fraction of a count; every other window is
    // the whole log's to the bit.
    assert_eq!(r.readings.len(), kept_readings.len());
    let resolution = whole.log.model.rig().hardware.resolution();
    let mut moved = std::collections::BTreeSet::new();
    for (k, (a, b)) in r.readings.iter().zip(&kept_readings).enumerate() {
        assert!((a - b).abs() < 0.25 * resolution, "reading {k}: {a} vs {b}");
        if a != b {
            moved.insert(k / n);
        }
    }
    assert!(moved.len() <= 1, "windows moved: {moved:?}");
    let chunk = format!("chunk {} of 13 (bytes {}–", lost + 2, c.chunk_start_offset);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.starts_with(&chunk) && w.contains("is damaged: ")),
        "{:?}",
        r.warnings
    );
    let pose = format!("pose {lost} of the run (from 0), by the logger's markers either side");
    assert!(
        r.warnings.iter().any(|w| w.contains(&pose)),
        "{:?}",
        r.warnings
    );
    assert_eq!(r.log.lost.len(), 1);
}

/// Found by the `mcap_log` fuzz target: an uncompressed chunk holding a
/// record longer than itself made mcap 0.26's reader overflow a subtraction
/// (a panic in a debug build). The read ends in a named error, not a panic.
#[test]
fn a_record_longer_than_its_uncompressed_chunk_is_an_error_not_a_panic() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/it/inputs/mcap-record-longer-than-its-chunk.mcap");
    let bytes = std::fs::read(&file).unwrap();
    let e = read(&bytes).map(|_| ()).expect_err("no pose can be read");
    assert_eq!(e.kind(), wirecal::ErrorKind::Log, "{e}");
    assert!(
        e.to_string()
            .contains("bad record at byte 90: it runs past the end of the uncompressed chunk holding it (byte 94); with no intact summary to say where the next chunk starts, the records after byte 90 were skipped"),
        "{e}"
    );
    // And a chunk length near 2^64 (found second) overflowed that check's own walk.
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/it/inputs/mcap-chunk-length-near-the-address-limit.mcap");
    let e = read(&std::fs::read(&file).unwrap())
        .map(|_| ())
        .expect_err("no pose can be read");
    assert_eq!(e.kind(), wirecal::ErrorKind::Log, "{e}");
    // A chunk in the summary section (found third) overflowed mcap's summary reader.
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/it/inputs/mcap-chunk-in-the-summary-section.mcap");
    assert!(read(&std::fs::read(&file).unwrap()).is_err());
}

/// A 7-joint arm's log (the FR3 on the isotropic rig, a drawn truth): the
/// poses and readings read back are those written, bit for bit; encoder
/// samples of another joint count are skipped, naming both counts.
#[test]
fn a_seven_joint_log_reads_back_bit_for_bit_and_other_joint_counts_are_named() {
    let fr3 = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/robots/fr3.toml");
    let (robot, rig) = log::asset_sources(fr3, "isotropic").unwrap();
    // The isotropic rig with a home and workspace of seven angles.
    let rig = wirecal::model::Source {
        path: rig.path,
        text: rig
            .text
            .replace(
                "home_deg = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
                "home_deg = [0.0, 0.0, 0.0, -90.0, 0.0, 90.0, 0.0]",
            )
            .replace(
                "min_deg = [-25.0, -15.0, -30.0, -40.0, -35.0, -60.0]",
                "min_deg = [-25.0, -15.0, -30.0, -120.0, -35.0, 60.0, -60.0]",
            )
            .replace(
                "max_deg = [25.0, 25.0, 15.0, 40.0, 35.0, 60.0]",
                "max_deg = [25.0, 25.0, 15.0, -60.0, 35.0, 120.0, 60.0]",
            ),
    };
    let meta = log::RunMetadata::new(Origin::Bench, &robot, &rig, 6, 100.0);
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta, true).unwrap();
    let model = rec.model().clone();
    assert_eq!(model.n_joints(), 7);
    // The middle half of each range.
    let ranges: Vec<(f64, f64)> = model
        .robot()
        .joints
        .iter()
        .map(|j| {
            let (lo, hi) = j.range;
            (lo + (hi - lo) / 4.0, hi - (hi - lo) / 4.0)
        })
        .collect();
    let set = poses::uniform(&ranges, 12, 5);
    let x = wirecal::truth::draw(&model, &wirecal::truth::Perturbation::DEFAULT, 3);
    rec.truth_params(&x).unwrap();
    let home = Pose::from_slice(model.home()).unwrap();
    let readings = record_model_run(&mut rec, &x, &home, &set, (0.5, 0.5, 100.0)).unwrap();
    let bytes = rec.finish().unwrap().into_inner();
    let r = read(&bytes).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    assert_eq!(r.log.model.n_joints(), 7);
    assert_eq!(r.poses.len(), set.len());
    for (a, b) in r.poses.iter().zip(&set) {
        assert_eq!(a.len(), 7);
        for j in 0..7 {
            assert_eq!(a[j].to_bits(), b[j].to_bits());
        }
    }
    assert_eq!(r.readings.len(), readings.len());
    for (a, b) in r.readings.iter().zip(&readings) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    assert_eq!(r.log.truth.as_ref().unwrap(), &x);
    // Encoder samples of six and of thirteen angles among the seven-angle ones.
    let q = set[0];
    let wires = wirecal::kinematics::readings(&model, &model.nominal_params(), &q);
    let mut messages = Vec::new();
    for k in 0..40u64 {
        let t = k * 10_000_000;
        let angles = match k % 10 {
            3 => q[..6].to_vec(),
            7 => vec![0.1; 13],
            _ => q.to_vec(),
        };
        let state = log::JointState {
            t_s: t as f64 * 1e-9,
            position_rad: angles,
        };
        messages.push((0, t, serde_json::to_string(&state).unwrap()));
        messages.push((1, t, lengths(&wires)));
    }
    let bytes = raw_log_with(
        &meta,
        &[
            (topic::JOINT_ENCODER, "wirecal.JointState"),
            (topic::WIRE_LENGTH, "wirecal.WireLength"),
        ],
        &messages,
    );
    let l = log::read_log(&bytes, Path::new("seven.mcap")).unwrap();
    assert_eq!(l.samples.len(), 32, "{:?}", l.warnings);
    let all = l.warnings.join("\n");
    assert!(
        all.contains(
            "skipped 4 joint encoder samples of 6 joint angles: expected 7 (one per joint of `fr3`)"
        ),
        "{all}"
    );
    assert!(
        all.contains("expected 1 to 12 joint angles, found 13"),
        "{all}"
    );
}
