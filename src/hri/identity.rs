//! Who stands in front, smoothed over the last frames: a majority vote over a sliding window
//! of per-frame identifications, so that one bad frame (a blur, a lost packet, a turned
//! head) neither makes the person vanish nor lets a stranger's one lucky match appear.
//!
//! # The rule
//! Each frame gives one observation: the best candidate at or above the gallery's threshold
//! (`Some(staff id, score)`), or nobody (no face, or nobody above the threshold). Over the
//! last [`IdentityOptions::window`] observations, the staff id with the most votes is the
//! answer when it has at least [`IdentityOptions::min_votes`] of them; its score is the mean
//! of its scores in the window. Ties go to the higher summed score (then the smaller id,
//! so the answer never depends on hash order). Otherwise the answer is nobody.
//!
//! With the defaults (window 5, 3 votes) a person appears on the third frame that matched
//! them, survives up to two bad frames in five, and disappears on the third frame without
//! them.

use std::collections::VecDeque;

use crate::error::{Error, Result};
use crate::matcher::StaffId;

/// Settings of the identity smoothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IdentityOptions {
    /// How many of the last frames vote (at least 1). Default 5.
    pub window: usize,
    /// Votes an id needs in the window to be the answer (1 to `window`). Default 3.
    pub min_votes: usize,
}

impl Default for IdentityOptions {
    fn default() -> Self {
        IdentityOptions {
            window: 5,
            min_votes: 3,
        }
    }
}

impl IdentityOptions {
    /// Checks that `1 <= min_votes <= window`.
    pub fn validate(&self) -> Result<()> {
        if self.window == 0 {
            return Err(Error::Parameter {
                name: "identity window",
                value: "0".into(),
                expected: "at least 1 frame",
            });
        }
        if self.min_votes == 0 || self.min_votes > self.window {
            return Err(Error::Parameter {
                name: "identity votes",
                value: self.min_votes.to_string(),
                expected: "between 1 and the window length",
            });
        }
        Ok(())
    }
}

/// One frame's identification, as the smoother sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// The best candidate at or above the threshold, `None` for nobody.
    pub best: Option<Vote>,
}

/// A frame's vote for one enrolled person.
#[derive(Clone, Debug, PartialEq)]
pub struct Vote {
    /// Who.
    pub staff_id: StaffId,
    /// The frame's score for them.
    pub score: f32,
}

/// The smoothed answer: who, with what mean score and how many votes.
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothedIdentity {
    /// The staff id with the most votes.
    pub staff_id: StaffId,
    /// The mean of its scores over the window.
    pub score: f32,
    /// Its votes in the window.
    pub votes: usize,
}

/// The sliding window of the last observations.
#[derive(Clone, Debug)]
pub struct IdentitySmoother {
    options: IdentityOptions,
    window: VecDeque<Observation>,
}

impl IdentitySmoother {
    /// An empty window.
    pub fn new(options: IdentityOptions) -> Result<Self> {
        options.validate()?;
        Ok(IdentitySmoother {
            options,
            window: VecDeque::with_capacity(options.window),
        })
    }

    /// Forgets every observation (after a pause in the stream).
    pub fn reset(&mut self) {
        self.window.clear();
    }

    /// Adds this frame's observation and gives the answer over the window.
    pub fn update(&mut self, observation: Observation) -> Option<SmoothedIdentity> {
        if self.window.len() == self.options.window {
            self.window.pop_front();
        }
        self.window.push_back(observation);
        self.answer()
    }

    /// The answer over the current window (see the module for the rule).
    pub fn answer(&self) -> Option<SmoothedIdentity> {
        // A window holds a handful of frames: a linear tally is the obvious and fast way.
        let mut tally: Vec<(&StaffId, usize, f32)> = Vec::new();
        for vote in self.window.iter().filter_map(|o| o.best.as_ref()) {
            match tally.iter_mut().find(|(t, _, _)| **t == vote.staff_id) {
                Some(entry) => {
                    entry.1 += 1;
                    entry.2 += vote.score;
                }
                None => tally.push((&vote.staff_id, 1, vote.score)),
            }
        }
        let best = tally.into_iter().max_by(|a, b| {
            a.1.cmp(&b.1)
                .then(a.2.total_cmp(&b.2))
                .then_with(|| b.0.cmp(a.0))
        })?;
        (best.1 >= self.options.min_votes).then(|| SmoothedIdentity {
            staff_id: best.0.clone(),
            score: best.2 / best.1 as f32,
            votes: best.1,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(id: Option<&str>, score: f32) -> Observation {
        Observation {
            best: id.map(|i| Vote {
                staff_id: StaffId::new(i).unwrap(),
                score,
            }),
        }
    }

    /// The slow obvious rule: count every id over the last `window` observations.
    fn reference(seq: &[Observation], o: IdentityOptions) -> Option<(String, usize)> {
        let last = &seq[seq.len().saturating_sub(o.window)..];
        let mut ids: Vec<String> = last
            .iter()
            .filter_map(|x| x.best.as_ref().map(|b| b.staff_id.to_string()))
            .collect();
        ids.sort();
        ids.dedup();
        let mut best: Option<(String, usize, f32)> = None;
        for id in ids {
            let hits: Vec<f32> = last
                .iter()
                .filter_map(|x| x.best.as_ref())
                .filter(|b| b.staff_id.to_string() == id)
                .map(|b| b.score)
                .collect();
            let (n, s) = (hits.len(), hits.iter().sum::<f32>());
            let better = match &best {
                None => true,
                Some((_, bn, bs)) => n > *bn || (n == *bn && s > *bs),
            };
            if better {
                best = Some((id, n, s));
            }
        }
        best.filter(|b| b.1 >= o.min_votes).map(|b| (b.0, b.1))
    }

    #[test]
    fn one_bad_frame_does_not_flip_the_answer() {
        let mut s = IdentitySmoother::new(IdentityOptions::default()).unwrap();
        let seq = [
            obs(None, 0.0),
            obs(Some("s1"), 0.9),
            obs(Some("s1"), 0.8),
            obs(Some("s1"), 0.7),
            obs(None, 0.0),
            obs(Some("s2"), 0.95),
            obs(Some("s1"), 0.9),
            obs(None, 0.0),
            obs(None, 0.0),
            obs(None, 0.0),
        ];
        let answers: Vec<Option<String>> = seq
            .iter()
            .map(|o| s.update(o.clone()).map(|a| a.staff_id.to_string()))
            .collect();
        let s1 = Some("s1".to_string());
        // Frame 4 (nobody) and frame 5 (a stranger's lucky match) do not flip it; at frame 7
        // only two of the last five frames are s1's.
        let mut expected = vec![None; 10];
        for e in &mut expected[3..=6] {
            *e = s1.clone();
        }
        assert_eq!(answers, expected);
    }

    #[test]
    fn matches_the_obvious_count_on_random_sequences() {
        // Fixed-seed LCG: ids s1..s3 or nobody, scores in [0.5, 1).
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 33) as u32
        };
        for (window, min_votes) in [(1, 1), (3, 2), (5, 3), (7, 2), (4, 4)] {
            let o = IdentityOptions { window, min_votes };
            let mut s = IdentitySmoother::new(o).unwrap();
            let mut seq = Vec::new();
            for _ in 0..300 {
                let k = next() % 4;
                let score = 0.5 + (next() % 1000) as f32 / 2000.0;
                let id = (k > 0).then(|| format!("s{k}"));
                seq.push(obs(id.as_deref(), score));
                let got = s
                    .update(seq[seq.len() - 1].clone())
                    .map(|a| (a.staff_id.to_string(), a.votes));
                assert_eq!(
                    got,
                    reference(&seq, o),
                    "window {window}, votes {min_votes}"
                );
            }
        }
    }

    #[test]
    fn bad_settings_are_refused() {
        for (window, min_votes) in [(0, 0), (3, 0), (3, 4)] {
            assert!(IdentitySmoother::new(IdentityOptions { window, min_votes }).is_err());
        }
    }
}
