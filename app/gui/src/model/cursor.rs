//! The one time cursor shared by every time-based view, with play/pause and a speed, and the
//! time range that zooms every time plot together.
//!
//! The range is app state, not plot state: every time plot is given it (and fits its y axis to
//! the data inside it) on every frame, so a change shows in full on the very next frame, and
//! drawing a view never changes it. Only the user does: the range box, "±5 s", "All", the wheel
//! over a time plot (zoom time about the pointer; shift or a horizontal wheel pans), a
//! double-click on one ("All").

use serde::{Deserialize, Serialize};

/// Where in the selected sequence every time view points, s from its first aligned sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TimeCursor {
    /// Cursor time, s.
    pub t_s: f64,
    /// Whether the cursor advances by itself.
    #[serde(skip)]
    pub playing: bool,
    /// Playback speed: seconds of recording per second of wall time.
    pub speed: f64,
    /// Whether a plain hover over a time plot moves the cursor (otherwise click or drag).
    pub follow_hover: bool,
    /// Length of the sequence the cursor runs over, s.
    #[serde(skip)]
    pub duration_s: f64,
    /// The time range every time plot shows, s; `None`: the whole sequence.
    #[serde(skip)]
    pub range: Option<[f64; 2]>,
    /// Wall-clock time (the window's input time, s) of the last [`TimeCursor::tick`].
    #[serde(skip)]
    pub last_tick_s: Option<f64>,
}

impl Default for TimeCursor {
    fn default() -> Self {
        TimeCursor { t_s: 0.0, playing: false, speed: 1.0, follow_hover: false, duration_s: 0.0, range: None, last_tick_s: None }
    }
}

/// Playback speeds offered, ×real time.
pub const SPEEDS: [f64; 7] = [0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0];

impl TimeCursor {
    /// Moves the cursor to `t_s`, kept inside the sequence.
    pub fn set(&mut self, t_s: f64) {
        self.t_s = if self.duration_s > 0.0 { t_s.clamp(0.0, self.duration_s) } else { t_s.max(0.0) };
    }

    /// Advances a playing cursor by `dt_s` of wall time; stops at the end.
    pub fn advance(&mut self, dt_s: f64) {
        if !self.playing {
            return;
        }
        self.set(self.t_s + dt_s * self.speed);
        if self.duration_s > 0.0 && self.t_s >= self.duration_s {
            self.playing = false;
        }
    }

    /// Advances a playing cursor to wall-clock time `now_s` (s): playback follows the clock,
    /// however many frames were drawn. A gap of more than a second (the window was hidden or
    /// stalled) counts as one frame's worth, not a jump.
    pub fn tick(&mut self, now_s: f64, frame_dt_s: f64) {
        let dt = match self.last_tick_s {
            Some(last) if now_s >= last && now_s - last <= 1.0 => now_s - last,
            Some(_) => frame_dt_s.clamp(0.0, 0.1),
            None => 0.0,
        };
        self.last_tick_s = Some(now_s);
        self.advance(dt);
    }

    /// Starts or pauses playback (from the start again when at the end).
    pub fn toggle_play(&mut self) {
        if !self.playing && self.duration_s > 0.0 && self.t_s >= self.duration_s {
            self.t_s = 0.0;
        }
        self.playing = !self.playing;
    }

    /// Shows `[t0, t1]` in every time plot.
    pub fn zoom_to(&mut self, t0: f64, t1: f64) {
        if t1 > t0 {
            self.range = Some([t0, t1]);
        }
    }

    /// Shows the whole sequence in every time plot.
    pub fn reset_zoom(&mut self) {
        self.range = None;
    }

    /// The range the time plots show for a sequence of `duration_s`: the chosen one, kept
    /// inside the sequence, or all of it.
    pub fn shown_range(&self, duration_s: f64) -> [f64; 2] {
        let full = [0.0, duration_s.max(1e-3)];
        match self.range {
            Some([t0, t1]) => {
                let (t0, t1) = (t0.max(0.0), t1.min(full[1]));
                if t1 - t0 > 1e-6 {
                    [t0, t1]
                } else {
                    full
                }
            }
            None => full,
        }
    }

    /// Zooms the range by `factor` (> 1: closer) about time `at_s`, within a sequence of
    /// `duration_s`; back to "All" once it covers the whole sequence.
    pub fn zoom_about(&mut self, at_s: f64, factor: f64, duration_s: f64) {
        let [t0, t1] = self.shown_range(duration_s);
        let factor = factor.clamp(0.1, 10.0);
        let min_span = 0.02_f64.min(duration_s);
        let span = ((t1 - t0) / factor).max(min_span);
        if span >= duration_s {
            self.range = None;
            return;
        }
        let f = ((at_s - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let start = (at_s - f * span).clamp(0.0, duration_s - span);
        self.range = Some([start, start + span]);
    }

    /// Moves the range by `dt_s` (later when positive), within a sequence of `duration_s`.
    pub fn pan_by(&mut self, dt_s: f64, duration_s: f64) {
        if self.range.is_none() {
            return;
        }
        let [t0, t1] = self.shown_range(duration_s);
        let start = (t0 + dt_s).clamp(0.0, (duration_s - (t1 - t0)).max(0.0));
        self.range = Some([start, start + (t1 - t0)]);
    }

    /// Index of the last sample at or before the cursor in `time_s`.
    pub fn index_in(&self, time_s: &[f64]) -> Option<usize> {
        if time_s.is_empty() {
            return None;
        }
        Some(time_s.partition_point(|&t| t <= self.t_s).saturating_sub(1).min(time_s.len() - 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn playback_advances_and_stops_at_the_end() {
        let mut c = TimeCursor { duration_s: 10.0, speed: 2.0, ..TimeCursor::default() };
        c.advance(1.0);
        assert_eq!(c.t_s, 0.0, "paused cursor stays");
        c.toggle_play();
        c.advance(1.0);
        assert_eq!(c.t_s, 2.0);
        c.advance(100.0);
        assert_eq!(c.t_s, 10.0);
        assert!(!c.playing);
        c.toggle_play();
        assert_eq!(c.t_s, 0.0, "play at the end restarts");
    }

    #[test]
    fn playback_follows_the_clock_not_the_frames() {
        let mut c = TimeCursor { duration_s: 100.0, playing: true, ..TimeCursor::default() };
        c.tick(10.0, 0.016);
        // Three slow frames over 2 s of wall time: 2 s of recording at 1×.
        c.tick(10.7, 0.016);
        c.tick(11.4, 0.016);
        c.tick(12.0, 0.016);
        assert!((c.t_s - 2.0).abs() < 1e-9, "{}", c.t_s);
        // A long stall counts as one frame, not a jump.
        c.tick(60.0, 0.016);
        assert!((c.t_s - 2.016).abs() < 1e-9, "{}", c.t_s);
    }

    #[test]
    fn the_range_is_kept_inside_the_sequence() {
        let mut c = TimeCursor::default();
        assert_eq!(c.shown_range(40.0), [0.0, 40.0]);
        c.zoom_to(30.0, 50.0);
        assert_eq!(c.shown_range(40.0), [30.0, 40.0], "clipped to a shorter sequence");
        assert_eq!(c.shown_range(20.0), [0.0, 20.0], "outside it: all of it");
        c.zoom_to(10.0, 20.0);
        c.zoom_about(15.0, 2.0, 40.0);
        assert_eq!(c.range, Some([12.5, 17.5]));
        c.pan_by(-100.0, 40.0);
        assert_eq!(c.range, Some([0.0, 5.0]));
        c.zoom_about(0.0, 0.01, 40.0);
        assert_eq!(c.range, None, "zoomed out past the whole sequence: All");
    }

    #[test]
    fn index_follows_time() {
        let c = TimeCursor { t_s: 0.012, ..TimeCursor::default() };
        assert_eq!(c.index_in(&[0.0, 0.005, 0.010, 0.015]), Some(2));
        assert_eq!(c.index_in(&[]), None);
    }
}
