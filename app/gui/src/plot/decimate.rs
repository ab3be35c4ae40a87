//! Long lines reduced to what the pixels can show: the minimum and maximum of each of a plot's
//! columns, in time order, the same picture as every sample at that width. A [`Pyramid`] per
//! series holds the extremes of aligned blocks of samples, so that a column costs a few block
//! reads, not every sample under it: zooming an hour-long flight reads about as many values per
//! frame as a two-minute one. [`LineCache`] keeps both between frames.

use std::collections::HashMap;

use egui_plot::PlotPoint;

/// Decimated lines kept between frames: recomputed only when the data, the visible time range
/// or the plot's width changes.
#[derive(Default)]
pub struct LineCache {
    lines: HashMap<(u64, String), (CacheKey, Vec<PlotPoint>)>,
    /// Each series' pyramid, by data and series, built the first time the series is drawn.
    pyramids: HashMap<(u64, String), Pyramid>,
    /// Lines decimated since the cache was made (for tests and the frame-time benchmark).
    pub recomputed: u64,
}

#[derive(PartialEq, Clone, Copy)]
struct CacheKey {
    x0: u64,
    x1: u64,
    columns: usize,
}

impl LineCache {
    /// The series `y` over `xs` of data `data_id`, min/max-decimated to `columns` over
    /// `x_range` by its pyramid (built here the first time).
    pub fn min_max(
        &mut self,
        data_id: u64,
        series: &str,
        xs: &[f64],
        y: impl Fn(usize) -> f64,
        x_range: [f64; 2],
        columns: usize,
    ) -> Vec<PlotPoint> {
        let key = CacheKey { x0: x_range[0].to_bits(), x1: x_range[1].to_bits(), columns };
        let id = (data_id, series.to_string());
        if let Some((k, points)) = self.lines.get(&id) {
            if *k == key {
                return points.clone();
            }
        }
        let pyramid = self.pyramids.entry(id.clone()).or_insert_with(|| Pyramid::new(xs.len(), &y));
        let points = decimate_by_pyramid(xs, &y, pyramid, x_range, columns);
        self.lines.insert(id, (key, points.clone()));
        self.recomputed += 1;
        points
    }
}

/// Samples per block of a [`Pyramid`]'s first level: the ends of a column are read sample by
/// sample (at most twice this), the rest block by block.
const LEAF: usize = 32;

/// The extremes of a run of samples, as scanning it finds them: the first
/// index of the smallest value and of the largest (NaN never wins; with none, the run's first
/// index and ±∞).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Extremes {
    lo: f64,
    lo_i: u32,
    hi: f64,
    hi_i: u32,
}

impl Extremes {
    fn empty(first: usize) -> Extremes {
        Extremes { lo: f64::INFINITY, lo_i: first as u32, hi: f64::NEG_INFINITY, hi_i: first as u32 }
    }

    fn push(&mut self, i: usize, v: f64) {
        if v < self.lo {
            (self.lo_i, self.lo) = (i as u32, v);
        }
        if v > self.hi {
            (self.hi_i, self.hi) = (i as u32, v);
        }
    }

    /// These, then `later`'s (the run right after): as scanning both would.
    fn then(mut self, later: &Extremes) -> Extremes {
        if later.lo < self.lo {
            (self.lo_i, self.lo) = (later.lo_i, later.lo);
        }
        if later.hi > self.hi {
            (self.hi_i, self.hi) = (later.hi_i, later.hi);
        }
        self
    }
}

/// The extremes of every aligned block of [`LEAF`]·2ᵏ samples of one series, level by level:
/// built once per series (one pass, about 1.5 bytes per sample), then any run of samples is
/// a few blocks and at most 2·[`LEAF`] single samples.
#[derive(Debug, Default)]
pub struct Pyramid {
    len: usize,
    levels: Vec<Vec<Extremes>>,
}

impl Pyramid {
    /// The pyramid of the `len` values `y(0..len)`.
    pub fn new(len: usize, y: impl Fn(usize) -> f64) -> Pyramid {
        assert!(u32::try_from(len).is_ok(), "a series of {len} samples: more than a pyramid indexes");
        let mut levels = Vec::new();
        let mut level: Vec<Extremes> = (0..len / LEAF)
            .map(|b| {
                let mut e = Extremes::empty(b * LEAF);
                for i in b * LEAF..(b + 1) * LEAF {
                    e.push(i, y(i));
                }
                e
            })
            .collect();
        while level.len() >= 2 {
            let up = level.chunks_exact(2).map(|pair| pair[0].then(&pair[1])).collect();
            levels.push(std::mem::replace(&mut level, up));
        }
        levels.push(level);
        Pyramid { len, levels }
    }

    /// The extremes of samples `a..b` (not empty), `y` the values it was built from.
    fn extremes(&self, y: &impl Fn(usize) -> f64, a: usize, b: usize) -> Extremes {
        let mut e = Extremes::empty(a);
        let mut i = a;
        while i < b && !i.is_multiple_of(LEAF) {
            e.push(i, y(i));
            i += 1;
        }
        // The largest aligned block that starts at i and ends by b, each time.
        while i + LEAF <= b {
            let mut k = 0;
            while k + 1 < self.levels.len() && i.is_multiple_of(LEAF << (k + 1)) && i + (LEAF << (k + 1)) <= b {
                k += 1;
            }
            e = e.then(&self.levels[k][i / (LEAF << k)]);
            i += LEAF << k;
        }
        while i < b {
            e.push(i, y(i));
            i += 1;
        }
        e
    }
}

/// The samples `(xs[i], y(i))` with `xs` inside `x_range` (plus one neighbour either side),
/// reduced to the first and last point and the minimum and maximum of each of `columns`
/// equal-width columns, in time order: the same picture as every sample at that width. Each
/// column's extremes come from `pyramid` (of the same `y`): a few blocks, not every sample.
pub fn decimate_by_pyramid(xs: &[f64], y: impl Fn(usize) -> f64, pyramid: &Pyramid, x_range: [f64; 2], columns: usize) -> Vec<PlotPoint> {
    let xs = &xs[..xs.len().min(pyramid.len)];
    let (start, end, width) = match reads(xs, x_range, columns) {
        Reads::Nothing => return Vec::new(),
        Reads::Every(range) => return range.map(|i| PlotPoint::new(xs[i], y(i))).collect(),
        Reads::Columns { start, end, width } => (start, end, width),
    };
    let [x0, _] = x_range;
    let columns = columns.max(1);
    let column = |x: f64| (((x - x0) / width).floor().max(0.0) as usize).min(columns - 1);
    let mut out = Vec::with_capacity(2 * columns + 4);
    out.push(PlotPoint::new(xs[start], y(start)));
    // The samples between the first and the last, column by column (the column of a sample
    // never decreases along a sorted time axis, so each column is one run of them).
    let (first, last) = (start + 1, end.saturating_sub(1));
    let mut a = first;
    while a < last {
        let c = column(xs[a]);
        let b = a + xs[a..last].partition_point(|&x| column(x) <= c);
        let e = pyramid.extremes(&y, a, b);
        let (p, q) = if e.lo_i <= e.hi_i { ((e.lo_i, e.lo), (e.hi_i, e.hi)) } else { ((e.hi_i, e.hi), (e.lo_i, e.lo)) };
        out.push(PlotPoint::new(xs[p.0 as usize], p.1));
        if q.0 != p.0 {
            out.push(PlotPoint::new(xs[q.0 as usize], q.1));
        }
        a = b;
    }
    if end - 1 > start {
        out.push(PlotPoint::new(xs[end - 1], y(end - 1)));
    }
    out
}

/// What a decimation of `xs` over `x_range` to `columns` reads.
enum Reads {
    /// No sample is in the range.
    Nothing,
    /// These samples, every one drawn: too few to decimate.
    Every(std::ops::Range<usize>),
    /// The samples `start..end` (the range's and a neighbour either side), in columns this wide.
    Columns { start: usize, end: usize, width: f64 },
}

fn reads(xs: &[f64], x_range: [f64; 2], columns: usize) -> Reads {
    let n = xs.len();
    let [x0, x1] = x_range;
    let start = xs.partition_point(|&x| x < x0).saturating_sub(1);
    let end = (xs.partition_point(|&x| x <= x1) + 1).min(n);
    let columns = columns.max(1);
    if end <= start {
        Reads::Nothing
    } else if end - start <= 2 * columns + 2 || x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        Reads::Every(start..end)
    } else {
        Reads::Columns { start, end, width: (x1 - x0) / columns as f64 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference, written apart from the code it checks: every sample scanned, column by
    /// column (what the app drew before the pyramid).
    fn decimate_min_max(xs: &[f64], y: impl Fn(usize) -> f64, x_range: [f64; 2], columns: usize) -> Vec<PlotPoint> {
        let n = xs.len();
        if n == 0 {
            return Vec::new();
        }
        let [x0, x1] = x_range;
        let start = xs.partition_point(|&x| x < x0).saturating_sub(1);
        let end = (xs.partition_point(|&x| x <= x1) + 1).min(n);
        if end <= start {
            return Vec::new();
        }
        let columns = columns.max(1);
        if end - start <= 2 * columns + 2 || x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
            return (start..end).map(|i| PlotPoint::new(xs[i], y(i))).collect();
        }
        let width = (x1 - x0) / columns as f64;
        let mut out = Vec::with_capacity(2 * columns + 4);
        out.push(PlotPoint::new(xs[start], y(start)));
        let mut col = usize::MAX;
        let (mut lo, mut hi) = (0usize, 0usize);
        let (mut lo_y, mut hi_y) = (f64::INFINITY, f64::NEG_INFINITY);
        let flush = |out: &mut Vec<PlotPoint>, lo: usize, hi: usize, lo_y: f64, hi_y: f64| {
            let (a, b) = if lo <= hi { ((lo, lo_y), (hi, hi_y)) } else { ((hi, hi_y), (lo, lo_y)) };
            out.push(PlotPoint::new(xs[a.0], a.1));
            if b.0 != a.0 {
                out.push(PlotPoint::new(xs[b.0], b.1));
            }
        };
        #[allow(clippy::needless_range_loop)] // `i` indexes both the times and the values
        for i in start + 1..end.saturating_sub(1) {
            let c = (((xs[i] - x0) / width).floor().max(0.0) as usize).min(columns - 1);
            if c != col {
                if col != usize::MAX {
                    flush(&mut out, lo, hi, lo_y, hi_y);
                }
                col = c;
                (lo, hi, lo_y, hi_y) = (i, i, f64::INFINITY, f64::NEG_INFINITY);
            }
            let v = y(i);
            if v < lo_y {
                (lo, lo_y) = (i, v);
            }
            if v > hi_y {
                (hi, hi_y) = (i, v);
            }
        }
        if col != usize::MAX {
            flush(&mut out, lo, hi, lo_y, hi_y);
        }
        if end - 1 > start {
            out.push(PlotPoint::new(xs[end - 1], y(end - 1)));
        }
        out
    }

    #[test]
    fn decimation_keeps_extremes_and_bounds_size() {
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|i| i as f64 * 0.005).collect();
        let ys: Vec<f64> = (0..n)
            .map(|i| {
                if i == 54_321 {
                    100.0
                } else if i == 7 {
                    -50.0
                } else {
                    (i as f64 * 0.01).sin()
                }
            })
            .collect();
        let y = |i: usize| ys[i];
        let out = decimate_by_pyramid(&xs, y, &Pyramid::new(n, y), [0.0, xs[n - 1]], 800);
        assert!(out.len() <= 2 * 800 + 2, "{} points", out.len());
        assert!(out.iter().any(|p| p.y == 100.0));
        assert!(out.iter().any(|p| p.y == -50.0));
        assert!(out.windows(2).all(|w| w[0].x <= w[1].x), "time order");
        assert_eq!(out.first().map(|p| p.x), Some(0.0));
        assert_eq!(out.last().map(|p| p.x), Some(xs[n - 1]));
    }

    #[test]
    fn decimation_of_a_zoomed_range_keeps_neighbours() {
        let xs: Vec<f64> = (0..1000).map(f64::from).collect();
        let y = |i: usize| i as f64;
        let out = decimate_by_pyramid(&xs, y, &Pyramid::new(xs.len(), y), [10.5, 20.5], 100);
        assert_eq!(out.first().map(|p| p.x), Some(10.0));
        assert_eq!(out.last().map(|p| p.x), Some(21.0));
    }

    #[test]
    fn cache_recomputes_only_on_change() {
        let xs: Vec<f64> = (0..10_000).map(f64::from).collect();
        let mut cache = LineCache::default();
        let y = |i: usize| (i % 7) as f64;
        let first = cache.min_max(1, "a", &xs, y, [0.0, 5000.0], 100);
        assert_eq!(cache.min_max(1, "a", &xs, y, [0.0, 5000.0], 100), first);
        assert_eq!(cache.recomputed, 1);
        cache.min_max(1, "a", &xs, y, [0.0, 6000.0], 100);
        cache.min_max(2, "a", &xs, y, [0.0, 6000.0], 100);
        assert_eq!(cache.recomputed, 3);
        assert_eq!(cache.pyramids.len(), 2, "one pyramid per data and series");
    }

    #[test]
    fn the_pyramid_draws_exactly_what_the_scan_draws() {
        // Noise with ties, NaN, ±∞, long flat runs and spikes; uneven times with a gap.
        let mut state = 11u64;
        let mut next = move || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 33) as f64 / (1u64 << 31) as f64
        };
        let n = 200_003;
        let mut t = 0.0;
        let xs: Vec<f64> = (0..n)
            .map(|i| {
                t += if i == 90_000 { 3.0 } else { 0.004 + 0.002 * next() };
                t
            })
            .collect();
        let ys: Vec<f64> = (0..n)
            .map(|i| match i % 9973 {
                0 => f64::NAN,
                1 => f64::INFINITY,
                2 => f64::NEG_INFINITY,
                _ if (50_000..60_000).contains(&i) => 1.5,
                _ => (next() * 8.0).round() / 8.0 + if i % 4001 == 0 { 40.0 } else { 0.0 },
            })
            .collect();
        let y = |i: usize| ys[i];
        let pyramid = Pyramid::new(n, y);
        let end = xs[n - 1];
        let ranges =
            [[0.0, end], [xs[1000], xs[150_000]], [xs[49_990], xs[60_100]], [xs[7], xs[8000]], [-5.0, end + 5.0], [xs[100], xs[300]]];
        for range in ranges {
            for columns in [1, 3, 97, 800, 1600, 5000] {
                let want = decimate_min_max(&xs, y, range, columns);
                let got = decimate_by_pyramid(&xs, y, &pyramid, range, columns);
                let bits = |p: &[PlotPoint]| p.iter().map(|p| (p.x.to_bits(), p.y.to_bits())).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "range {range:?}, {columns} columns");
            }
        }
        // A whole hour at 200 Hz reads a few blocks per column, not every sample.
        let hour = 720_000;
        let xs: Vec<f64> = (0..hour).map(|i| i as f64 * 0.005).collect();
        let reads = std::cell::Cell::new(0usize);
        let y = |i: usize| {
            reads.set(reads.get() + 1);
            (i as f64 * 0.01).sin()
        };
        let pyramid = Pyramid::new(hour, y);
        reads.set(0);
        let points = decimate_by_pyramid(&xs, y, &pyramid, [0.0, xs[hour - 1]], 800);
        assert!(points.len() <= 2 * 800 + 2);
        assert!(reads.get() < 100_000, "{} values read for 800 columns of {hour} samples", reads.get());
    }
}
