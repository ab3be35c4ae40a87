//! The one time cursor shared by every time-based view, with play/pause and a speed, and the
//! time range that zooms every time plot together.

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
    /// A time range every time plot should zoom to on the next frame.
    #[serde(skip)]
    pub pending_range: Option<[f64; 2]>,
    /// Every time plot should fit its data again on the next frame.
    #[serde(skip)]
    pub pending_reset: bool,
    /// The time range the time plots showed last frame.
    #[serde(skip)]
    pub visible: Option<[f64; 2]>,
}

impl Default for TimeCursor {
    fn default() -> Self {
        TimeCursor {
            t_s: 0.0,
            playing: false,
            speed: 1.0,
            follow_hover: false,
            duration_s: 0.0,
            pending_range: None,
            pending_reset: false,
            visible: None,
        }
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

    /// Starts or pauses playback (from the start again when at the end).
    pub fn toggle_play(&mut self) {
        if !self.playing && self.duration_s > 0.0 && self.t_s >= self.duration_s {
            self.t_s = 0.0;
        }
        self.playing = !self.playing;
    }

    /// Asks every time plot to show `[t0, t1]`.
    pub fn zoom_to(&mut self, t0: f64, t1: f64) {
        if t1 > t0 {
            self.pending_range = Some([t0, t1]);
        }
    }

    /// Asks every time plot to show the whole sequence.
    pub fn reset_zoom(&mut self) {
        self.pending_reset = true;
        self.pending_range = None;
    }

    /// Forgets one-frame requests once every plot has seen them.
    pub fn end_frame(&mut self) {
        self.pending_range = None;
        self.pending_reset = false;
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
    fn index_follows_time() {
        let c = TimeCursor { t_s: 0.012, ..TimeCursor::default() };
        assert_eq!(c.index_in(&[0.0, 0.005, 0.010, 0.015]), Some(2));
        assert_eq!(c.index_in(&[]), None);
    }
}
