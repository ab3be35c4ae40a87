//! Hostile files and paths, through the real binary under a memory limit: every case ends in a
//! clear error or warning naming the file and the reason, never an abort, and never with an
//! input changed or a device replaced. Here the runner and its checks, shared with
//! [`super::hostile_zips`], and the cases of files, folders, models and outputs.
//!
//! The big cases are built small: a 2 GiB file of NUL bytes is sparse. Each run has an
//! address-space limit ([`MEMORY_LIMIT`]) and a time limit; what needs root (device nodes, a
//! small tmpfs for a full disk) is skipped, said, where it cannot be set up.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use driftlab_engine::dataset::{self, synthetic};

/// Address space a run may take: the 1.5 GB the issue of bounded memory allows (virtual memory,
/// a stricter bound than the resident memory `/usr/bin/time -v` reports).
const MEMORY_LIMIT: u64 = 1536 << 20;

/// Longest a run may take before it counts as hung.
const TIME_LIMIT: Duration = Duration::from_secs(120);

/// Runs `driftlab args…` under [`MEMORY_LIMIT`] (through `prlimit`, or the shell's `ulimit -v`)
/// and [`TIME_LIMIT`], with few threads so that the address space does not grow with the
/// machine's cores.
pub(super) fn run(args: &[&str]) -> Output {
    let exe = env!("CARGO_BIN_EXE_driftlab");
    let mut command = if has_prlimit() {
        let mut c = Command::new("prlimit");
        c.arg(format!("--as={MEMORY_LIMIT}")).arg("--").arg(exe).args(args);
        c
    } else {
        let mut c = Command::new("sh");
        c.arg("-c").arg(format!("ulimit -v {} && exec \"$0\" \"$@\"", MEMORY_LIMIT >> 10)).arg(exe).args(args);
        c
    };
    command.env("RAYON_NUM_THREADS", "2").env("MALLOC_ARENA_MAX", "2").stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
    let mut child = command.spawn().expect("runs");
    let start = Instant::now();
    // Drain both pipes while waiting, so that a large output cannot block the child.
    let mut stdout = child.stdout.take().expect("piped");
    let mut stderr = child.stderr.take().expect("piped");
    let out_reader = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = std::io::Read::read_to_end(&mut stdout, &mut v);
        v
    });
    let err_reader = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = std::io::Read::read_to_end(&mut stderr, &mut v);
        v
    });
    let status = loop {
        if let Some(status) = child.try_wait().expect("waits") {
            break status;
        }
        if start.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            panic!("driftlab {args:?} still runs after {TIME_LIMIT:?}: hung");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Output { status, stdout: out_reader.join().expect("stdout"), stderr: err_reader.join().expect("stderr") }
}

fn has_prlimit() -> bool {
    Command::new("prlimit").arg("--version").stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success())
}

pub(super) fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Asserts a run that ended by itself (no signal, no abort, no panic) with a failure whose
/// message holds every one of `words`; returns the message.
pub(super) fn refused(out: &Output, words: &[&str]) -> String {
    let err = stderr(out);
    no_abort(out);
    assert!(!out.status.success(), "expected a refusal, got success:\n{err}");
    for w in words {
        assert!(err.contains(w), "the message lacks {w:?}:\n{err}");
    }
    err
}

/// Asserts a run that ended by itself: an exit code (not a signal), not 134 (abort), no panic.
pub(super) fn no_abort(out: &Output) {
    let err = stderr(out);
    assert!(out.status.code().is_some(), "killed by a signal ({:?}):\n{err}", out.status);
    assert_ne!(out.status.code(), Some(134), "aborted:\n{err}");
    assert!(!err.contains("panicked") && !err.contains("memory allocation of"), "{err}");
}

/// Asserts a successful run; returns its standard error.
fn succeeded(out: &Output) -> String {
    no_abort(out);
    let err = stderr(out);
    assert!(out.status.success(), "failed:\n{err}");
    err
}

pub(super) fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// A short synthetic flight written as a EuRoC folder `root/name` (IMU and full ground truth at
/// 200 Hz).
fn flight(root: &Path, name: &str, seconds: f64) -> PathBuf {
    let config = synthetic::SyntheticConfig { name: name.into(), duration_s: seconds, ..synthetic::SyntheticConfig::adis16448(3) };
    let dir = root.join(name);
    dataset::write_euroc(&synthetic::generate(&config), &dir).expect("writes the flight");
    dir
}

pub(super) const IMU: &str = "mav0/imu0/data.csv";
pub(super) const GT: &str = "mav0/state_groundtruth_estimate0/data.csv";

/// Every regular file under `dir` with its bytes, to compare before and after a run.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        if d.is_file() {
            out.push((d.clone(), std::fs::read(&d).expect("read")));
            continue;
        }
        for e in std::fs::read_dir(&d).expect("list").flatten() {
            stack.push(e.path());
        }
    }
    out.sort();
    out
}

/// A zip of `entries` (name, writer of its contents), deflated, each entry's bytes streamed
/// through the zip crate's writer as they are made (never held whole).
/// A zip entry's name and what writes its contents.
type EntryWriter<'a> = (&'a str, &'a mut dyn FnMut(&mut dyn Write));

pub(super) fn zip_of(path: &Path, entries: &mut [EntryWriter<'_>]) {
    let file = std::fs::File::create(path).expect("create");
    let mut zip = zip::ZipWriter::new(std::io::BufWriter::new(file));
    for (name, write) in entries.iter_mut() {
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .compression_level(Some(1))
            .large_file(true);
        zip.start_file(*name, options).expect("entry");
        write(&mut zip);
    }
    zip.finish().expect("finish").flush().expect("flush");
}

#[test]
fn runaway_files_in_a_folder_are_refused_without_being_read() {
    let tmp = tempfile::tempdir().expect("tmp");
    let seq = flight(tmp.path(), "seq", 5.0);
    // A sparse 2 GiB file of NUL bytes.
    std::fs::File::create(seq.join(IMU)).expect("create").set_len(2 << 30).expect("sparse");
    let out = run(&["eval", "--dataset", path(&seq), "--no-calib"]);
    refused(&out, &["mav0/imu0/data.csv:1", "longer than 65536 bytes", "binary data"]);

    // A FIFO where the IMU file belongs: refused, not waited on.
    std::fs::remove_file(seq.join(IMU)).expect("rm");
    if mkfifo(&seq.join(IMU)) {
        let out = run(&["eval", "--dataset", path(&seq), "--no-calib"]);
        refused(&out, &["mav0/imu0/data.csv", "a FIFO, not a regular file"]);
    }
    // A device node (a copy of /dev/zero) there: refused, not read for ever.
    let _ = std::fs::remove_file(seq.join(IMU));
    if mknod(&seq.join(IMU), 1, 5) {
        let out = run(&["eval", "--dataset", path(&seq), "--no-calib"]);
        refused(&out, &["mav0/imu0/data.csv", "a character device, not a regular file"]);
    }
}

#[test]
fn duplicate_entries_and_ground_truth_out_of_range() {
    let tmp = tempfile::tempdir().expect("tmp");
    let seq = flight(tmp.path(), "seq", 20.0);
    let imu = std::fs::read(seq.join(IMU)).expect("read");
    let gt = std::fs::read_to_string(seq.join(GT)).expect("read");

    // Two entries named mav0/imu0/data.csv (the writer refuses a repeated name: renamed after).
    let dup = tmp.path().join("dup.zip");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&dup).expect("create"));
    let stored = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for name in [IMU, "mav0/imu0/data.cs_", GT] {
        zip.start_file(name, stored).expect("entry");
        zip.write_all(if name == GT { gt.as_bytes() } else { &imu }).expect("write");
    }
    zip.finish().expect("finish");
    let mut bytes = std::fs::read(&dup).expect("read");
    let (from, to) = (b"mav0/imu0/data.cs_", b"mav0/imu0/data.csv");
    let mut i = 0;
    while let Some(at) = bytes[i..].windows(from.len()).position(|w| w == from) {
        bytes[i + at..i + at + to.len()].copy_from_slice(to);
        i += at + to.len();
    }
    std::fs::write(&dup, &bytes).expect("write");
    let out = run(&["eval", "--dataset", path(&dup), "--no-calib"]);
    refused(&out, &["dup.zip", "two entries named mav0/imu0/data.csv", "entries 1 and 2"]);

    // One position of 1e300 and one speed of 5 km/s: skipped with their lines, the rest evaluated.
    let mut lines: Vec<String> = gt.lines().map(String::from).collect();
    let mut fields: Vec<String> = lines[500].split(',').map(String::from).collect();
    fields[1] = "1e300".into();
    lines[500] = fields.join(",");
    let mut fields: Vec<String> = lines[900].split(',').map(String::from).collect();
    fields[8] = "5000".into();
    lines[900] = fields.join(",");
    std::fs::write(seq.join(GT), lines.join("\n") + "\n").expect("write");
    let out = run(&["eval", "--dataset", path(&seq), "--no-calib", "--json", "-"]);
    let err = succeeded(&out);
    assert!(err.contains("mav0/state_groundtruth_estimate0/data.csv:501: skipped 2 rows beyond ground truth's physical range"), "{err}");
    assert!(err.contains("lines 501, 901; first position (1e300, "), "{err}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let ate = &report["sequences"][0]["position"]["ate_60s"];
    assert!(ate["raw/raw"].is_number() && ate["pb/pgt"].is_number(), "ATE is computed: {ate}");
}

#[test]
fn no_overlap_is_an_error_at_either_end() {
    let tmp = tempfile::tempdir().expect("tmp");
    let seq = flight(tmp.path(), "seq", 20.0);
    let imu = std::fs::read_to_string(seq.join(IMU)).expect("read");
    let gt = std::fs::read_to_string(seq.join(GT)).expect("read");
    let (imu_header, imu_rows) = imu.split_once('\n').expect("header");
    let (gt_header, gt_rows) = gt.split_once('\n').expect("header");
    let (imu_rows, gt_rows): (Vec<&str>, Vec<&str>) = (imu_rows.lines().collect(), gt_rows.lines().collect());
    let half = gt_rows.len() / 2;
    // Ground truth's first half, the IMU from its last state on (one sample shared); then the
    // ground truth's second half with the IMU up to its first state.
    for (what, imu_part, gt_part) in [("end", &imu_rows[half - 1..], &gt_rows[..half]), ("start", &imu_rows[..=half], &gt_rows[half..])] {
        std::fs::write(seq.join(IMU), format!("{imu_header}\n{}\n", imu_part.join("\n"))).expect("write");
        std::fs::write(seq.join(GT), format!("{gt_header}\n{}\n", gt_part.join("\n"))).expect("write");
        let out = run(&["eval", "--dataset", path(&seq), "--no-calib", "--json", "-"]);
        let err = refused(&out, &["do not overlap", "1 IMU sample inside", "state_groundtruth_estimate0/data.csv"]);
        assert!(out.stdout.is_empty(), "{what}: no report for nothing: {err}");
    }
}

/// A copy of the bundled synthetic gyroscope network in `dir/gyro`, its `model.json` changed by
/// `edit`; returns `dir`.
fn edited_gyro(dir: &Path, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/calib/synthetic/gyro");
    let gyro = dir.join("gyro");
    std::fs::create_dir_all(&gyro).expect("mkdir");
    std::fs::copy(bundled.join("weights.safetensors"), gyro.join("weights.safetensors")).expect("copy");
    let mut meta: serde_json::Value = serde_json::from_slice(&std::fs::read(bundled.join("model.json")).expect("read")).expect("JSON");
    edit(&mut meta);
    std::fs::write(gyro.join("model.json"), serde_json::to_vec_pretty(&meta).expect("JSON")).expect("write");
    dir.to_path_buf()
}

#[test]
fn model_folders_with_impossible_or_implausible_networks() {
    let tmp = tempfile::tempdir().expect("tmp");
    let eval = |dir: &Path, extra: &[&str]| {
        let mut args = vec!["eval", "--synthetic-seed", "3", "--calib", path(dir), "--json", "-"];
        args.extend_from_slice(if extra.is_empty() { &["--to-s", "30"] } else { extra });
        run(&args)
    };
    // Dilations whose receptive field overflows, and one 200 times a flight: refused at load.
    let d = edited_gyro(&tmp.path().join("overflow"), |m| m["architecture"]["dilations"] = serde_json::json!([1, 4, 16, 1i64 << 62]));
    refused(&eval(&d, &[]), &["overflow/gyro/model.json", "receptive field", "overflows"]);
    let d = edited_gyro(&tmp.path().join("long"), |m| m["architecture"]["dilations"] = serde_json::json!([1, 4, 16, 1_000_000]));
    refused(&eval(&d, &[]), &["long/gyro/model.json", "receptive field of 6000126 samples"]);
    // A field longer than the sequence is a warning, naming the network.
    let d = edited_gyro(&tmp.path().join("wide"), |m| m["architecture"]["dilations"] = serde_json::json!([1, 4, 16, 1000]));
    let err = succeeded(&eval(&d, &["--to-s", "10"]));
    assert!(err.contains("wide/gyro: receptive field of 6126 samples, longer than the 2001 samples calibrated"), "{err}");

    // model.json and the weights disagree on normalisation: refused.
    let d = edited_gyro(&tmp.path().join("norm"), |m| m["input_std"][1] = serde_json::json!(123.0));
    refused(&eval(&d, &[]), &["norm/gyro/weights.safetensors", "input_std[1]", "disagree on normalisation"]);

    // Far from its input, against the training data's largest correction: a warning.
    let d = edited_gyro(&tmp.path().join("far"), |m| m["max_correction"] = serde_json::json!(1e-6));
    let err = succeeded(&eval(&d, &[]));
    assert!(err.contains("far/gyro: NN − RAW reaches") && err.contains("more than 10 times the largest correction"), "{err}");

    // Finite weights scaled by 1e30, checksum fixed: NN beyond the physical range, refused.
    let d = edited_gyro(&tmp.path().join("scaled"), |_| {});
    let weights = d.join("gyro/weights.safetensors");
    let mut bytes = std::fs::read(&weights).expect("read");
    let header_len = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + header_len]).expect("header");
    let [start, end] = [0, 1].map(|i| header["head.bias"]["data_offsets"][i].as_u64().expect("offset") as usize + 8 + header_len);
    for chunk in bytes[start..end].chunks_exact_mut(4) {
        let v = f32::from_le_bytes(chunk.try_into().expect("4 bytes"));
        chunk.copy_from_slice(&(if v == 0.0 { 1e30 } else { v * 1e30 }).to_le_bytes());
    }
    std::fs::write(&weights, &bytes).expect("write");
    let sha = driftlab_engine::calib::weights::sha256_hex(&bytes);
    let meta_path = d.join("gyro/model.json");
    let mut meta: serde_json::Value = serde_json::from_slice(&std::fs::read(&meta_path).expect("read")).expect("JSON");
    meta["weights_sha256"] = serde_json::json!(sha);
    std::fs::write(&meta_path, serde_json::to_vec_pretty(&meta).expect("JSON")).expect("write");
    let out = eval(&d, &[]);
    refused(&out, &["scaled/gyro", "beyond the gyroscope's physical range of ±35 rad/s"]);
    assert!(out.stdout.is_empty());
    // A FIFO as model.json: refused before it is read.
    let d = tmp.path().join("fifo");
    std::fs::create_dir_all(d.join("gyro")).expect("mkdir");
    if mkfifo(&d.join("gyro/model.json")) {
        refused(&eval(&d, &[]), &["fifo/gyro/model.json", "a FIFO"]);
    }
}

#[test]
fn outputs_onto_inputs_are_refused_and_the_inputs_stay_whole() {
    let tmp = tempfile::tempdir().expect("tmp");
    let seq = flight(tmp.path(), "seq", 5.0);
    let before = snapshot(&seq);
    let imu = seq.join(IMU);
    let out = run(&["eval", "--dataset", path(&seq), "--no-calib", "--json", path(&imu)]);
    refused(&out, &["--json", "lies inside the input folder", "refused"]);
    let out = run(&["export", "--dataset", path(&seq), "--figure", "signals", "--out", path(&imu)]);
    refused(&out, &["--out", "lies inside the input folder"]);
    let out = run(&["eval", "--dataset", path(&seq), "--no-calib", "--csv", path(&seq)]);
    refused(&out, &["--csv", "is the input"]);
    assert_eq!(snapshot(&seq), before, "the input folder is byte-identical");

    let zip = tmp.path().join("seq.zip");
    zip_of(&zip, &mut [(IMU, &mut |w| w.write_all(&before.iter().find(|(p, _)| p.ends_with(IMU)).expect("imu").1).expect("w"))]);
    let zip_bytes = std::fs::read(&zip).expect("read");
    let out = run(&["record", "--dataset", path(&zip), "--out", path(&zip), "--no-calib"]);
    refused(&out, &["--out", "is the input", "seq.zip"]);
    // The same file under another name (a hard link) is the same input.
    let link = tmp.path().join("link.zip");
    std::fs::hard_link(&zip, &link).expect("hard link");
    let out = run(&["eval", "--dataset", path(&zip), "--no-calib", "--json", path(&link)]);
    refused(&out, &["--json", "is the input"]);
    assert_eq!(std::fs::read(&zip).expect("read"), zip_bytes, "the zip is byte-identical");
    // A model folder is an input too.
    let model = edited_gyro(&tmp.path().join("model"), |_| {});
    let out = run(&["eval", "--synthetic-seed", "3", "--calib", path(&model), "--json", path(&model.join("gyro/model.json"))]);
    refused(&out, &["--json", "lies inside the input folder"]);
}

#[test]
fn devices_fifos_and_links_are_written_through_not_replaced() {
    let tmp = tempfile::tempdir().expect("tmp");
    let eval_to = |target: &Path| run(&["eval", "--synthetic-seed", "3", "--to-s", "5", "--no-calib", "--json", path(target)]);
    // A symbolic link: its target is replaced, the link stays.
    let target = tmp.path().join("target.json");
    std::fs::write(&target, "old").expect("write");
    let link = tmp.path().join("link.json");
    std::os::unix::fs::symlink(&target, &link).expect("symlink");
    succeeded(&eval_to(&link));
    assert!(std::fs::symlink_metadata(&link).expect("meta").file_type().is_symlink());
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&target).expect("read")).expect("JSON in the target");
    assert_eq!(report["sequences"][0]["name"], "synthetic_03");

    // A FIFO: written through to its reader.
    let fifo = tmp.path().join("fifo");
    if mkfifo(&fifo) {
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(&fifo).expect("reads the FIFO"))
        };
        succeeded(&eval_to(&fifo));
        // Checked first: a FIFO replaced by a file would leave its reader waiting for ever.
        assert!(is_fifo(&fifo), "still a FIFO");
        let got = reader.join().expect("reader");
        let report: serde_json::Value = serde_json::from_slice(&got).expect("JSON through the FIFO");
        assert_eq!(report["sequences"][0]["name"], "synthetic_03");
    }
    // A device (a copy of /dev/null): still a device after; one that is full says so.
    let null = tmp.path().join("null");
    if mknod(&null, 1, 3) {
        succeeded(&eval_to(&null));
        assert!(is_char_device(&null), "still a device");
        let full = tmp.path().join("full");
        assert!(mknod(&full, 1, 7), "a second node");
        refused(&eval_to(&full), &["full", "disk full"]);
        assert!(is_char_device(&full), "still a device");
    }
    // Standard output by name.
    let out = run(&["eval", "--synthetic-seed", "3", "--to-s", "5", "--no-calib", "--json", "/dev/stdout"]);
    succeeded(&out);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on standard output");
    assert_eq!(report["sequences"][0]["name"], "synthetic_03");
}

#[test]
fn a_full_disk_during_record_leaves_no_partial_recording() {
    let tmp = tempfile::tempdir().expect("tmp");
    let out = run(&["record", "--flight-minutes", "1e9", "--no-calib", "--out", path(&tmp.path().join("x.rrd"))]);
    refused(&out, &["--flight-minutes", "more than the 8388608 one synthetic flight may have"]);
    let mnt = tmp.path().join("small");
    std::fs::create_dir_all(&mnt).expect("mkdir");
    let mounted = Command::new("mount").args(["-t", "tmpfs", "-o", "size=256k", "tmpfs", path(&mnt)]).stderr(Stdio::null()).status();
    if !mounted.is_ok_and(|s| s.success()) {
        println!("skipped the full disk: cannot mount a small tmpfs here (needs root); /dev/full is checked in the device case");
        assert!(!tmp.path().join("x.rrd").exists());
        return;
    }
    struct Unmount<'a>(&'a Path);
    impl Drop for Unmount<'_> {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(self.0).status();
        }
    }
    let _unmount = Unmount(&mnt);
    let rrd = mnt.join("flight.rrd");
    let out = run(&["record", "--synthetic-seed", "3", "--to-s", "30", "--no-calib", "--out", path(&rrd)]);
    refused(&out, &["flight.rrd", "disk full"]);
    let left: Vec<_> = std::fs::read_dir(&mnt).expect("list").flatten().map(|e| e.file_name()).collect();
    assert!(left.is_empty(), "nothing is left behind: {left:?}");
}

fn mkfifo(at: &Path) -> bool {
    let ok = Command::new("mkfifo").arg(at).status().is_ok_and(|s| s.success());
    if !ok {
        println!("skipped a FIFO case: mkfifo {} failed", at.display());
    }
    ok
}

/// A character device node `major:minor` at `at` (root only).
fn mknod(at: &Path, major: u32, minor: u32) -> bool {
    let ok = Command::new("mknod")
        .arg(at)
        .args(["c", &major.to_string(), &minor.to_string()])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        println!("skipped a device case: mknod {} c {major} {minor} failed (needs root)", at.display());
    }
    ok
}

fn is_fifo(p: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_fifo())
}

fn is_char_device(p: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_char_device())
}
