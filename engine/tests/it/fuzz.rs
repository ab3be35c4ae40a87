//! Property tests: the readers never panic, whatever the bytes.

use std::io::Write;

use driftlab_engine::dataset::table::{parse, TimeUnit};
use driftlab_engine::dataset::{self, LoadOptions};
use proptest::prelude::*;

fn euroc_like() -> impl Strategy<Value = String> {
    let field = prop_oneof![
        Just("0.5".to_string()),
        Just("-1.25e-3".to_string()),
        Just("1.40363657975856E+018".to_string()),
        Just("NaN".to_string()),
        Just("".to_string()),
        Just("x".to_string()),
        Just("1403715273262142976".to_string()),
        Just("1403715273.262142".to_string()),
        Just("1403715273262142".to_string()),
        "[0-9.eE+-]{0,12}",
    ];
    let row = prop::collection::vec(field, 0..9).prop_map(|f| f.join(","));
    prop::collection::vec(row, 0..40).prop_map(|rows| rows.join("\n"))
}

/// A file's name and bytes.
type Named = (String, Vec<u8>);

/// Small valid recordings in every format and compression (`ros_bags.py tiny`, written by
/// rosbags), or `None`, said once, where the writer or the EuRoC data is absent.
fn recordings() -> Option<&'static [Named]> {
    static SEEDS: std::sync::OnceLock<Option<Vec<Named>>> = std::sync::OnceLock::new();
    SEEDS
        .get_or_init(|| {
            let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
            let euroc = std::env::var_os("DRIFTLAB_EUROC").map_or_else(|| root.join("../shared/euroc"), std::path::PathBuf::from);
            let python = root.join(".tools/rosbags/bin/python");
            if !python.is_file() || !euroc.join("V1_02_medium").is_dir() {
                println!("skipped: the bag and MCAP readers' property test needs rosbags (`make setup`) and EuRoC V1_02_medium");
                return None;
            }
            let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz_recordings");
            let ok = std::process::Command::new(&python)
                .arg(root.join("engine/tests/ros_bags.py"))
                .arg(&euroc)
                .arg(&out)
                .arg("tiny")
                .status()
                .is_ok_and(|s| s.success());
            assert!(ok, "ros_bags.py tiny failed");
            let mut seeds: Vec<Named> = std::fs::read_dir(out.join("tiny"))
                .expect("written")
                .map(|e| e.expect("entry").path())
                .map(|p| (p.file_name().expect("name").to_string_lossy().into_owned(), std::fs::read(&p).expect("read")))
                .collect();
            seeds.sort();
            assert_eq!(seeds.len(), 6, "{:?}", seeds.iter().map(|s| &s.0).collect::<Vec<_>>());
            Some(seeds)
        })
        .as_deref()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn bag_and_mcap_readers_never_panic(which in 0usize..6, cut in 0.0f64..1.1, flips in prop::collection::vec((0.0f64..1.0, any::<u8>()), 0..8)) {
        let Some(seeds) = recordings() else { return Ok(()) };
        let (name, valid) = &seeds[which];
        let mut bytes = valid.clone();
        for (at, b) in flips {
            let i = ((at * bytes.len() as f64) as usize).min(bytes.len() - 1);
            bytes[i] ^= b;
        }
        bytes.truncate(((cut * valid.len() as f64) as usize).min(valid.len()));
        let tmp = tempfile::tempdir().expect("tmp");
        let path = tmp.path().join(name);
        std::fs::write(&path, &bytes).expect("write");
        let _ = dataset::load(&path, &LoadOptions::default(), &driftlab_engine::progress::Silent);
        let topics = LoadOptions { imu_topic: Some("/imu0".into()), pose_topic: Some("/pose".into()), ..LoadOptions::default() };
        let _ = dataset::load(&path, &topics, &driftlab_engine::progress::Silent);
        // MCAP from memory, as the app's file picker hands it over.
        if name.ends_with(".mcap") {
            let _ = dataset::load_zip_bytes(name, bytes, &topics);
        }
    }

    #[test]
    fn table_parser_never_panics_on_bytes(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        let _ = parse("fuzz.csv", &bytes, 6, TimeUnit::Nanoseconds, &mut Vec::new());
        let _ = parse("fuzz.txt", &bytes, 7, TimeUnit::Seconds, &mut Vec::new());
        let _ = parse("fuzz.csv", &bytes, 6, TimeUnit::NanosecondsOrInferred, &mut Vec::new());
    }

    #[test]
    fn table_parser_never_panics_on_near_csv(text in euroc_like()) {
        let mut warnings = Vec::new();
        if let Ok(rows) = parse("fuzz.csv", text.as_bytes(), 6, TimeUnit::Nanoseconds, &mut warnings) {
            prop_assert!(rows.timestamp_ns.windows(2).all(|w| w[0] < w[1]), "kept rows increase");
            prop_assert!(rows.values.iter().all(|v| v.is_finite()));
        }
        // The unit inferred from the stamps (seconds, microseconds): the same guarantees.
        if let Ok(rows) = parse("fuzz.csv", text.as_bytes(), 6, TimeUnit::NanosecondsOrInferred, &mut warnings) {
            prop_assert!(rows.timestamp_ns.windows(2).all(|w| w[0] < w[1]), "kept rows increase");
            prop_assert!(rows.values.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn zip_reader_never_panics(cut in 0usize..4000, flips in prop::collection::vec((0usize..4000, any::<u8>()), 0..8), imu in euroc_like()) {
        let tmp = tempfile::tempdir().expect("tmp");
        let path = tmp.path().join("seq.zip");
        let mut buf = std::io::Cursor::new(Vec::new());
        {
            let mut zip = zip::ZipWriter::new(&mut buf);
            let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
            zip.start_file("mav0/imu0/data.csv", options).expect("entry");
            zip.write_all(imu.as_bytes()).expect("write");
            zip.start_file("mav0/state_groundtruth_estimate0/data.csv", options).expect("entry");
            zip.write_all(b"1,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n2,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n").expect("write");
            zip.finish().expect("finish");
        }
        let mut bytes = buf.into_inner();
        for (at, b) in flips {
            if let Some(x) = bytes.get_mut(at) {
                *x ^= b;
            }
        }
        bytes.truncate(cut.max(1));
        std::fs::write(&path, &bytes).expect("write");
        let _ = dataset::load(&path, &LoadOptions::default(), &driftlab_engine::progress::Silent);
    }
}
