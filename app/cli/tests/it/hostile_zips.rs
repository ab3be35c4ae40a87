//! Hostile zips through the real binary: an entry that inflates to 2 GiB of NUL bytes or of
//! commas, rows past the inflation caps, each refused at a stated cap; the zips built small by
//! hand (a 2 GiB entry in a few MB) with a check that they are true zips. The runner and its
//! limits are [`super::hostile_files`]'s.

use std::io::Write;
use std::path::Path;

use super::hostile_files::{no_abort, path, refused, run, stderr, zip_of, GT, IMU};

/// A zip at `path` whose one entry `name` inflates to `size` bytes of `byte` (up to 4 GiB),
/// written by hand in a moment: the deflate stream is one fixed-Huffman block of a literal and
/// then matches of 258 bytes at distance 1 (13 bits each, so 2 GiB take 13.5 MB), with the
/// entry's true CRC-32. `more` are added as stored entries.
fn bomb(path: &Path, name: &str, byte: u8, size: u64, more: &[(&str, &[u8])]) {
    assert!((1..u64::from(u32::MAX)).contains(&size) && byte < 144, "one entry without zip64, a literal of 8 bits");
    let mut bits = BitWriter::default();
    bits.put(1, 1); // the last block
    bits.put(1, 2); // fixed Huffman codes
    bits.code(0x30 + u32::from(byte), 8); // the literal
    let one_match = |bits: &mut BitWriter| {
        bits.code(0xc5, 8); // length 258 (symbol 285)
        bits.code(0, 5); // distance 1 (distance code 0)
    };
    // Eight matches are 104 bits, 13 bytes: from the second group of eight on, the writer's
    // state repeats, so that group's bytes are copied rather than written bit by bit.
    let matches = (size - 1) / 258;
    let groups = matches / 8;
    let mut left = matches;
    if groups >= 2 {
        (0..8).for_each(|_| one_match(&mut bits));
        let start = bits.out.len();
        (0..8).for_each(|_| one_match(&mut bits));
        let pattern = bits.out[start..].to_vec();
        assert_eq!(pattern.len(), 13);
        for _ in 2..groups {
            bits.out.extend_from_slice(&pattern);
        }
        left -= groups * 8;
    }
    (0..left).for_each(|_| one_match(&mut bits));
    for _ in 0..(size - 1) % 258 {
        bits.code(0x30 + u32::from(byte), 8);
    }
    bits.code(0, 7); // end of block (symbol 256)
    let deflated = bits.finish();
    let crc = crc32_repeated(byte, size);
    /// One entry as the headers give it: name, method (8 deflated, 0 stored), CRC-32, sizes.
    struct Entry<'a> {
        name: &'a str,
        method: u16,
        crc: u32,
        csize: u32,
        size: u32,
        data: Vec<u8>,
    }
    let mut entries = vec![Entry { name, method: 8, crc, csize: deflated.len() as u32, size: size as u32, data: deflated }];
    for (n, data) in more {
        entries.push(Entry {
            name: n,
            method: 0,
            crc: crc32(data),
            csize: data.len() as u32,
            size: data.len() as u32,
            data: data.to_vec(),
        });
    }
    let mut zip = Vec::new();
    let mut central = Vec::new();
    let le16 = |v: &mut Vec<u8>, x: u16| v.extend_from_slice(&x.to_le_bytes());
    let le32 = |v: &mut Vec<u8>, x: u32| v.extend_from_slice(&x.to_le_bytes());
    for Entry { name: n, method, crc, csize, size, data } in &entries {
        let offset = zip.len() as u32;
        le32(&mut zip, 0x0403_4b50);
        for x in [20, 0, *method, 0, 0x21] {
            le16(&mut zip, x);
        }
        for x in [*crc, *csize, *size] {
            le32(&mut zip, x);
        }
        le16(&mut zip, n.len() as u16);
        le16(&mut zip, 0);
        zip.extend_from_slice(n.as_bytes());
        zip.extend_from_slice(data);
        le32(&mut central, 0x0201_4b50);
        for x in [20, 20, 0, *method, 0, 0x21] {
            le16(&mut central, x);
        }
        for x in [*crc, *csize, *size] {
            le32(&mut central, x);
        }
        for x in [n.len() as u16, 0, 0, 0, 0] {
            le16(&mut central, x);
        }
        le32(&mut central, 0);
        le32(&mut central, offset);
        central.extend_from_slice(n.as_bytes());
    }
    let (cd_offset, cd_size) = (zip.len() as u32, central.len() as u32);
    zip.extend_from_slice(&central);
    le32(&mut zip, 0x0605_4b50);
    for x in [0, 0, entries.len() as u16, entries.len() as u16] {
        le16(&mut zip, x);
    }
    le32(&mut zip, cd_size);
    le32(&mut zip, cd_offset);
    le16(&mut zip, 0);
    std::fs::write(path, zip).expect("write the zip");
}

/// Bits in deflate's order: values from their lowest bit, Huffman codes from their highest.
#[derive(Default)]
struct BitWriter {
    out: Vec<u8>,
    acc: u64,
    n: u32,
}

impl BitWriter {
    fn put(&mut self, value: u32, bits: u32) {
        self.acc |= u64::from(value) << self.n;
        self.n += bits;
        while self.n >= 8 {
            self.out.push(self.acc as u8);
            self.acc >>= 8;
            self.n -= 8;
        }
    }
    /// A Huffman code of `bits` bits, its first bit the code's highest.
    fn code(&mut self, code: u32, bits: u32) {
        self.put(code.reverse_bits() >> (32 - bits), bits);
    }
    fn finish(mut self) -> Vec<u8> {
        if self.n > 0 {
            self.out.push(self.acc as u8);
        }
        self.out
    }
}

fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xedb8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

/// CRC-32 of `n` copies of `byte`, by zlib's combination of CRCs (doubling), not byte by byte.
fn crc32_repeated(byte: u8, n: u64) -> u32 {
    fn times(mat: &[u32; 32], mut vec: u32) -> u32 {
        let (mut sum, mut i) = (0, 0);
        while vec != 0 {
            if vec & 1 != 0 {
                sum ^= mat[i];
            }
            vec >>= 1;
            i += 1;
        }
        sum
    }
    fn square(mat: &[u32; 32]) -> [u32; 32] {
        std::array::from_fn(|k| times(mat, mat[k]))
    }
    /// The CRC of `a` followed by `b` bytes whose CRC is `crc_b`.
    fn combine(crc_a: u32, crc_b: u32, mut b: u64) -> u32 {
        let mut odd = [0u32; 32];
        odd[0] = 0xedb8_8320;
        for (k, slot) in odd.iter_mut().enumerate().skip(1) {
            *slot = 1 << (k - 1);
        }
        let mut even = square(&odd);
        odd = square(&even);
        let mut crc = crc_a;
        loop {
            even = square(&odd);
            if b & 1 != 0 {
                crc = times(&even, crc);
            }
            b >>= 1;
            if b == 0 {
                break;
            }
            odd = square(&even);
            if b & 1 != 0 {
                crc = times(&odd, crc);
            }
            b >>= 1;
            if b == 0 {
                break;
            }
        }
        crc ^ crc_b
    }
    let (mut block_len, mut block_crc) = (1u64, crc32(&[byte]));
    let (mut total_len, mut total_crc) = (0u64, 0u32);
    let mut left = n;
    while left > 0 {
        if left & 1 != 0 {
            total_crc = if total_len == 0 { block_crc } else { combine(total_crc, block_crc, block_len) };
            total_len += block_len;
        }
        left >>= 1;
        if left > 0 {
            block_crc = combine(block_crc, block_crc, block_len);
            block_len *= 2;
        }
    }
    total_crc
}

fn small_gt() -> &'static [u8] {
    b"1,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n2,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n"
}

#[test]
fn the_bomb_maker_makes_true_zips() {
    // Small enough to inflate whole here, so that the crate checks sizes and CRC-32.
    let tmp = tempfile::tempdir().expect("tmp");
    for (byte, size) in [(0u8, 1u64), (b',', 258), (0, 259), (b',', 2065), (0, 4386), (b',', 100_003)] {
        let p = tmp.path().join("b.zip");
        bomb(&p, "x", byte, size, &[("y", b"hello")]);
        let mut archive = zip::ZipArchive::new(std::fs::File::open(&p).expect("open")).expect("a zip");
        let mut inflated = Vec::new();
        std::io::Read::read_to_end(&mut archive.by_name("x").expect("entry"), &mut inflated).expect("inflates, CRC checked");
        assert_eq!(inflated, vec![byte; size as usize]);
        let mut y = Vec::new();
        std::io::Read::read_to_end(&mut archive.by_name("y").expect("entry"), &mut y).expect("reads");
        assert_eq!(y, b"hello");
    }
    assert_eq!(crc32_repeated(b'a', 1000), crc32(&[b'a'; 1000]));
}

#[test]
fn zip_bombs_stop_at_a_stated_cap() {
    let tmp = tempfile::tempdir().expect("tmp");
    // 2 GiB of NUL bytes in 13.5 MB: refused at the first line's length, not read.
    let nul = tmp.path().join("nul.zip");
    bomb(&nul, IMU, 0, 2 << 30, &[(GT, small_gt())]);
    let archive = zip::ZipArchive::new(std::fs::File::open(&nul).expect("open")).expect("a zip");
    assert_eq!(archive.decompressed_size(), Some((2 << 30) + small_gt().len() as u128), "it inflates to 2 GiB");
    assert!(std::fs::metadata(&nul).expect("meta").len() < 16 << 20, "from a few MB");
    let before = std::fs::read(&nul).expect("read");
    let out = run(&["eval", "--dataset", path(&nul), "--no-calib"]);
    refused(&out, &["nul.zip!mav0/imu0/data.csv:1", "longer than 65536 bytes"]);

    // 2 GiB of commas: a row has at most its width + 2 fields.
    let commas = tmp.path().join("commas.zip");
    bomb(&commas, IMU, b',', 2 << 30, &[(GT, small_gt())]);
    let out = run(&["eval", "--dataset", path(&commas), "--no-calib"]);
    refused(&out, &["commas.zip!mav0/imu0/data.csv:1", "expected 7 fields, found more than 9"]);

    // Valid rows past the absolute cap, and past the ratio cap: each says which and how to raise it.
    let rows = tmp.path().join("rows.zip");
    let row = |w: &mut dyn Write, bytes: u64| {
        let mut written = 0;
        let mut k = 0u64;
        let mut buf = Vec::with_capacity(1 << 20);
        while written < bytes {
            buf.clear();
            while buf.len() < 1 << 20 {
                let _ = writeln!(buf, "{},0.01,0.02,0.03,0.1,0.2,9.81", 1_000_000_000 + k * 5_000_000);
                k += 1;
            }
            w.write_all(&buf).expect("write");
            written += buf.len() as u64;
        }
    };
    zip_of(&rows, &mut [(IMU, &mut |w| row(w, 18 << 20)), (GT, &mut |w| w.write_all(small_gt()).expect("write"))]);
    let out = run(&["eval", "--dataset", path(&rows), "--no-calib", "--max-inflate", "8MiB"]);
    refused(&out, &["rows.zip!mav0/imu0/data.csv", "inflates past 8 MiB", "--max-inflate 32MiB"]);
    let out = run(&["eval", "--dataset", path(&rows), "--no-calib", "--max-inflate", "2x"]);
    refused(&out, &["rows.zip!mav0/imu0/data.csv", "more than 2 times its compressed size", "--max-inflate 20x"]);
    // Raised, the same rows read (and fail later, on their own ground truth).
    let out = run(&["eval", "--dataset", path(&rows), "--no-calib", "--max-inflate", "1GiB,1000x"]);
    let err = stderr(&out);
    no_abort(&out);
    assert!(!err.contains("inflates"), "{err}");
    let out = run(&["eval", "--dataset", path(&rows), "--max-inflate", "lots"]);
    refused(&out, &["--max-inflate", "not a size (for example 2GiB) or a ratio (for example 1000x)"]);
    assert_eq!(std::fs::read(&nul).expect("read"), before, "the input is untouched");
}
