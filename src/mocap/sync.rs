//! Frame-number bookkeeping of one NatNet stream. Motive numbers frames consecutively and stamps each at
//! capture. A frame that continues the stream (its number ahead of the last, by as many frames as its
//! timestamp moved on) is passed on; one at or a little below the last is a late or repeated datagram and is
//! dropped; any other number (Motive restarted and counts from 0 again, the i32 counter wrapped, a damaged
//! datagram, a number that skips ahead while its timestamp moved one frame) is held, not believed, until a
//! few frames in a row continue from it: then the stream re-synchronises there and the held frames are
//! passed on. One bad number therefore costs at most that frame, never the session.

/// How far ahead of the last frame a number may jump and still continue the stream (10 s at 120 Hz).
pub const MAX_FORWARD: i64 = 1200;
/// How far behind the last frame a number counts as stale (2 s at 120 Hz); further back is a restart.
pub const STALE_WINDOW: i64 = 240;
/// Frames in a row that confirm a new numbering.
pub const CONFIRM: usize = 3;
/// How far apart consecutive frames of a candidate numbering may be.
const CANDIDATE_STEP: i64 = 10;
/// Candidate numberings followed at once (damaged numbers interleaved with a restarted stream's).
const CANDIDATES: usize = 8;

/// What became of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// It continues the stream; `missed` frame numbers were skipped since the last.
    Accept { missed: u64 },
    /// At or a little below the last frame: a late or repeated datagram, dropped.
    Stale,
    /// Far from the stream: held unless the next frames continue from it.
    Unconfirmed,
    /// It confirmed a new numbering: the stream continues from it, the frames held for it released.
    Resync,
}

/// A numbering the stream may have moved to.
#[derive(Debug, Clone)]
struct Run<T> {
    last: i32,
    frames: Vec<T>,
    /// When it was last extended (frames seen).
    touched: u64,
}

/// The state of one stream; `T` is the frame handed back when it is passed on.
#[derive(Debug, Clone)]
pub struct FrameSync<T> {
    /// The last accepted frame's number and Motive timestamp, s.
    last: Option<(i32, f64)>,
    /// Motive's frame period, s, from consecutive frames (0: not known yet).
    period_s: f64,
    runs: Vec<Run<T>>,
    seen: u64,
}

impl<T> Default for FrameSync<T> {
    fn default() -> Self {
        Self { last: None, period_s: 0.0, runs: Vec::new(), seen: 0 }
    }
}

impl<T> FrameSync<T> {
    /// Judges `frame`, numbered `n` and stamped `t_s` by Motive: the verdict, and the frames to pass on, in
    /// order (none, this one, or on a re-synchronisation the held ones and this one).
    pub fn see(&mut self, n: i32, t_s: f64, frame: T) -> (Verdict, Vec<T>) {
        self.seen += 1;
        let Some((last, last_t)) = self.last else {
            self.last = Some((n, t_s));
            return (Verdict::Accept { missed: 0 }, vec![frame]);
        };
        let d = i64::from(n) - i64::from(last);
        let dt = t_s - last_t;
        // A skip over missed frames must have taken their time (within half a period each way).
        let p = self.period_s;
        let plausible = d == 1 || p <= 0.0 || !dt.is_finite() || (dt - d as f64 * p).abs() <= 0.5 * p;
        if (1..=MAX_FORWARD).contains(&d) && plausible {
            // The next frame's timestamp sets the period, unless it disagrees with the period known (a
            // damaged timestamp): then the stream's clock moves on by one period instead.
            let mut t = t_s;
            if d == 1 {
                let sane = dt.is_finite() && dt > 0.0 && dt < 1.0;
                if p <= 0.0 && sane {
                    self.period_s = dt;
                } else if p > 0.0 && sane && (dt - p).abs() <= 0.5 * p {
                    self.period_s = 0.9 * p + 0.1 * dt;
                } else if p > 0.0 {
                    t = last_t + p;
                }
            }
            self.last = Some((n, t));
            self.runs.clear();
            return (Verdict::Accept { missed: (d - 1) as u64 }, vec![frame]);
        }
        let stale_or = |v: Verdict| if (-STALE_WINDOW..=0).contains(&d) { Verdict::Stale } else { v };
        // Not the stream's next frame: it may continue a new numbering.
        if let Some(k) =
            self.runs.iter().position(|r| (1..=CANDIDATE_STEP).contains(&(i64::from(n) - i64::from(r.last))))
        {
            let run = &mut self.runs[k];
            run.last = n;
            run.touched = self.seen;
            run.frames.push(frame);
            if run.frames.len() >= CONFIRM {
                let run = self.runs.swap_remove(k);
                self.runs.clear();
                self.last = Some((n, t_s));
                return (Verdict::Resync, run.frames);
            }
            return (stale_or(Verdict::Unconfirmed), Vec::new());
        }
        // A repeat of a candidate's last frame: dropped.
        if self.runs.iter().any(|r| r.last == n) {
            return (Verdict::Stale, Vec::new());
        }
        if self.runs.len() >= CANDIDATES
            && let Some(oldest) = self.runs.iter().enumerate().min_by_key(|(_, r)| r.touched).map(|(i, _)| i)
        {
            self.runs.swap_remove(oldest);
        }
        self.runs.push(Run { last: n, frames: vec![frame], touched: self.seen });
        (stale_or(Verdict::Unconfirmed), Vec::new())
    }

    /// The last frame number the stream accepted.
    pub fn last(&self) -> Option<i32> {
        self.last.map(|(n, _)| n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frames at 120 Hz, each stamped with its own time; the verdicts, and every number passed on.
    fn run(sync: &mut FrameSync<i32>, frames: impl IntoIterator<Item = i32>, out: &mut Vec<i32>) -> Vec<Verdict> {
        frames
            .into_iter()
            .map(|n| {
                let (v, pass) = sync.see(n, f64::from(n) / 120.0, n);
                out.extend(pass);
                v
            })
            .collect()
    }

    #[test]
    fn a_stream_counts_gaps_and_drops_stale_frames() {
        let (mut s, mut out) = (FrameSync::default(), Vec::new());
        let v = run(&mut s, [10, 11, 14, 13, 14, 15], &mut out);
        use Verdict::*;
        assert_eq!(
            v,
            [Accept { missed: 0 }, Accept { missed: 0 }, Accept { missed: 2 }, Stale, Stale, Accept { missed: 0 }]
        );
        assert_eq!(out, [10, 11, 14, 15]);
    }

    #[test]
    fn one_far_frame_costs_only_itself() {
        let (mut s, mut out) = (FrameSync::default(), Vec::new());
        run(&mut s, [100, 101], &mut out);
        let t = |n: i32| f64::from(n) / 120.0;
        // One corrupted number far ahead (or from a foreign stream): the real frames go on.
        assert_eq!(s.see(i32::MAX, t(102), 0).0, Verdict::Unconfirmed);
        assert_eq!(s.see(102, t(102), 102).0, Verdict::Accept { missed: 0 });
        assert_eq!(s.see(-5_000_000, t(103), 0).0, Verdict::Unconfirmed);
        assert_eq!(s.see(103, t(103), 103).0, Verdict::Accept { missed: 0 });
        // A low bit flipped in the number: 16 frames ahead, stamped one frame on. Not a gap.
        assert_eq!(s.see(104 ^ 16, t(104), 0).0, Verdict::Unconfirmed);
        assert_eq!(s.see(104, t(104), 104).0, Verdict::Accept { missed: 0 });
        // A real gap: the timestamps moved on with the numbers.
        assert_eq!(s.see(110, t(110), 110).0, Verdict::Accept { missed: 5 });
        assert_eq!(s.last(), Some(110));
    }

    #[test]
    fn a_restart_or_a_wrap_resynchronises_and_loses_no_frame() {
        use Verdict::*;
        // Motive restarted: its numbers start again at 0.
        let (mut s, mut out) = (FrameSync::default(), Vec::new());
        run(&mut s, 50_000..50_010, &mut out);
        out.clear();
        assert_eq!(
            run(&mut s, 0..5, &mut out),
            [Unconfirmed, Unconfirmed, Resync, Accept { missed: 0 }, Accept { missed: 0 }]
        );
        assert_eq!(out, [0, 1, 2, 3, 4], "the held frames are passed on");
        // A restart soon after the start: the new numbers fall in the stale window, and still take over.
        let (mut s, mut out) = (FrameSync::default(), Vec::new());
        run(&mut s, 100..110, &mut out);
        assert_eq!(run(&mut s, 0..4, &mut out), [Stale, Stale, Resync, Accept { missed: 0 }]);
        // The i32 counter wraps.
        let (mut s, mut out) = (FrameSync::default(), Vec::new());
        run(&mut s, [i32::MAX - 1, i32::MAX], &mut out);
        run(&mut s, [i32::MIN, i32::MIN + 1, i32::MIN + 2, i32::MIN + 3], &mut out);
        assert_eq!(out.len(), 6);
        assert_eq!(s.last(), Some(i32::MIN + 3));
    }

    #[test]
    fn a_bogus_first_frame_and_interleaved_damage_still_resynchronise() {
        // The first frame is damaged; the real stream, interleaved with damaged numbers, takes over.
        let (mut s, mut out) = (FrameSync::default(), Vec::new());
        let frames = [7_000_000, 1, 99_999, 2, -42, 77, 3, 123_456, 4];
        run(&mut s, frames, &mut out);
        assert_eq!(&out[1..], [1, 2, 3, 4]);
    }
}
