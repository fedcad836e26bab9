//! Feature selection when the user names no features: which observation columns carry the
//! demonstrations' progress, judged from the demos alone.
//!
//! The paper chose "the features most relevant for determining the agent's reward" by hand.
//! Here each column is dropped by the first of these rules that it meets, in this order:
//! 1. **Constant**: it never changes in any demo.
//! 2. **Moves on its own**: at `same_course` (90%) or more of the steps where some demo
//!    changes it, every demo has the same value (within 5% of its range): it follows one course
//!    whatever the demonstrator does (a rolling enemy, a clock).
//! 3. **Moves back and forth**: its range in a demo is below `directedness` (10%) of the path it
//!    travels there (the sum of its step changes), summed over the demos: a joint angle or a
//!    velocity of a gait, a posture flag that flips to and fro.
//! 4. **A flag without pay** (only where the demos have a `reward` column): it changes on fewer
//!    than `rare` (5%) of the steps, and fewer than `paid` (half) of its changes fall within
//!    `reward_window` (2) steps of a nonzero reward. A key that pays when taken stays; a posture
//!    flag, a life counter or a death flag (failures pay nothing) goes.
//! 5. **Determined by others**: taking the survivors by directedness, most directed first, a
//!    feature whose value the ones before it predict with R^2 of at least `determined` (0.85)
//!    goes (nearest neighbour in another demo, each predictor scaled to its range): a flag
//!    for being on a ladder, given the position; a heading that the corridor's position fixes.
//!
//! What is kept is then grouped into factors as before ([`super::identify_factors`]).

use std::fmt;

use super::identify::changed;
use super::FeatureSet;
use crate::error::{Error, Result};

/// Thresholds of the selection rules (the module doc says what each does).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelectParams {
    /// Least share of a feature's change steps on which every demo agrees for "moves on its own".
    pub same_course: f64,
    /// Least range / path length of a kept feature.
    pub directedness: f64,
    /// Share of steps below which a feature that changes counts as a flag.
    pub rare: f64,
    /// Least share of a flag's changes that coincide with a reward.
    pub paid: f64,
    /// Steps either side of a change in which a reward counts as coinciding.
    pub reward_window: usize,
    /// R^2 from which a feature is determined by the more directed ones.
    pub determined: f64,
}

impl Default for SelectParams {
    fn default() -> Self {
        SelectParams { same_course: 0.9, directedness: 0.1, rare: 0.05, paid: 0.5, reward_window: 2, determined: 0.85 }
    }
}

impl SelectParams {
    fn check(&self) -> Result<()> {
        for (name, v) in [
            ("same_course", self.same_course),
            ("directedness", self.directedness),
            ("rare", self.rare),
            ("paid", self.paid),
            ("determined", self.determined),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(Error::parameter(name, format!("must be in [0, 1], got {v}")));
            }
        }
        Ok(())
    }
}

/// Why a feature was left out.
#[derive(Debug, Clone, PartialEq)]
pub enum Dropped {
    /// It never changes.
    Constant,
    /// Every demo has the same value on this share of its change steps.
    OwnCourse {
        /// The share.
        share: f64,
    },
    /// Its range is this share of its path.
    BackAndForth {
        /// Range / path length.
        directedness: f64,
    },
    /// A rarely changing feature whose changes seldom coincide with a reward.
    Unpaid {
        /// Changes that coincide with a reward.
        paid: usize,
        /// All its changes.
        changes: usize,
    },
    /// Predicted by these features with this R^2.
    Determined {
        /// The predictors.
        by: Vec<String>,
        /// Leave-one-demo-out R^2.
        r2: f64,
    },
}

impl fmt::Display for Dropped {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Dropped::Constant => write!(f, "constant in every demo"),
            Dropped::OwnCourse { share } => {
                write!(f, "moves on its own: every demo has the same value at {:.0}% of its changes", 100.0 * share)
            }
            Dropped::BackAndForth { directedness } => {
                write!(f, "moves back and forth: its range is {:.1}% of the path it travels", 100.0 * directedness)
            }
            Dropped::Unpaid { paid, changes } => {
                write!(f, "a flag without pay: {paid} of its {changes} changes come with a reward")
            }
            Dropped::Determined { by, r2 } => write!(f, "determined by {} (R^2 {r2:.2})", by.join(", ")),
        }
    }
}

/// What [`select_features`] chose.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// The kept features, in column order.
    pub kept: Vec<String>,
    /// The others, in column order, each with its reason.
    pub dropped: Vec<(String, Dropped)>,
}

impl Selection {
    /// One line per feature: what was chosen, what was dropped and why.
    pub fn lines(&self) -> Vec<String> {
        let mut lines = vec![format!("features chosen: {}", self.kept.join(", "))];
        lines.extend(self.dropped.iter().map(|(name, why)| format!("  dropped {name}: {why}")));
        lines
    }
}

/// Chooses among the features of `set` (every observation column). `rewards`, one per demo and
/// step, where the demos have a `reward` column. An error when nothing is left.
pub fn select_features(set: &FeatureSet, rewards: Option<&[Vec<f64>]>, params: &SelectParams) -> Result<Selection> {
    params.check()?;
    let p = set.names.len();
    let columns: Vec<Vec<Vec<f64>>> =
        (0..p).map(|f| set.demos.iter().map(|d| (0..d.len).map(|t| d.at(t, f, p)).collect()).collect()).collect();
    let mut verdict: Vec<Option<Dropped>> = vec![None; p];
    let mut directedness = vec![0.0; p];
    for f in 0..p {
        let demos = &columns[f];
        let (changes, steps) = change_count(demos);
        directedness[f] = directedness_of(demos);
        verdict[f] = if changes == 0 {
            Some(Dropped::Constant)
        } else if let Some(share) = own_course(demos).filter(|&s| s >= params.same_course) {
            Some(Dropped::OwnCourse { share })
        } else if directedness[f] < params.directedness {
            Some(Dropped::BackAndForth { directedness: directedness[f] })
        } else if let Some(rewards) = rewards.filter(|_| (changes as f64) < params.rare * steps as f64) {
            let paid = paid_changes(demos, rewards, params.reward_window);
            ((paid as f64) < params.paid * changes as f64).then_some(Dropped::Unpaid { paid, changes })
        } else {
            None
        };
    }
    // Rule 5 over the survivors, most directed first.
    let mut order: Vec<usize> = (0..p).filter(|&f| verdict[f].is_none()).collect();
    order.sort_by(|&a, &b| directedness[b].total_cmp(&directedness[a]));
    if set.demos.len() >= 2 {
        for (k, &f) in order.iter().enumerate().skip(1) {
            let before = &order[..k];
            let r2 = nearest_neighbour_r2(&columns, before, f);
            if r2 >= params.determined {
                let by = before.iter().map(|&g| set.names[g].clone()).collect();
                verdict[f] = Some(Dropped::Determined { by, r2 });
            }
        }
    }
    let kept: Vec<String> = (0..p).filter(|&f| verdict[f].is_none()).map(|f| set.names[f].clone()).collect();
    let dropped = (0..p).filter_map(|f| verdict[f].clone().map(|why| (set.names[f].clone(), why))).collect();
    let selection = Selection { kept, dropped };
    if selection.kept.is_empty() {
        return Err(Error::Failed(format!(
            "no feature is left to segment on ({}); name them with --features",
            selection.lines()[1..].iter().map(|l| l.trim()).collect::<Vec<_>>().join("; ")
        )));
    }
    Ok(selection)
}

/// (smallest, largest) of `values`.
fn bounds<'a>(values: impl IntoIterator<Item = &'a f64>) -> (f64, f64) {
    values.into_iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
}

/// (steps on which the feature changes, all steps), over the demos.
fn change_count(demos: &[Vec<f64>]) -> (usize, usize) {
    let changes = demos.iter().map(|x| x.windows(2).filter(|w| changed(w[0], w[1])).count()).sum();
    let steps = demos.iter().map(|x| x.len().saturating_sub(1)).sum();
    (changes, steps)
}

/// Range over path length, summed over the demos.
fn directedness_of(demos: &[Vec<f64>]) -> f64 {
    let (mut range, mut path) = (0.0, 0.0);
    for x in demos {
        let (lo, hi) = bounds(x);
        if x.len() >= 2 {
            range += hi - lo;
            path += x.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>();
        }
    }
    if path > 0.0 {
        range / path
    } else {
        0.0
    }
}

/// Share of the steps (up to the shortest demo) where some demo changes the feature at which
/// every demo holds the same value, within 5% of the feature's range; `None` for fewer than two
/// demos or no change in that span.
fn own_course(demos: &[Vec<f64>]) -> Option<f64> {
    if demos.len() < 2 {
        return None;
    }
    let len = demos.iter().map(Vec::len).min()?;
    let (lo, hi) = bounds(demos.iter().flatten());
    let tolerance = 0.05 * (hi - lo);
    let (mut changing, mut same) = (0usize, 0usize);
    for t in 1..len {
        if demos.iter().any(|x| changed(x[t - 1], x[t])) {
            changing += 1;
            let (a, b) = bounds(demos.iter().map(|x| &x[t]));
            same += usize::from(b - a <= tolerance);
        }
    }
    (changing > 0).then(|| same as f64 / changing as f64)
}

/// Changes from step t-1 to t with a nonzero reward on rows t-1-window..=t-1+window (row t-1's
/// reward is what the action leading to row t earned).
fn paid_changes(demos: &[Vec<f64>], rewards: &[Vec<f64>], window: usize) -> usize {
    let mut paid = 0;
    for (x, r) in demos.iter().zip(rewards) {
        for t in 1..x.len() {
            if changed(x[t - 1], x[t]) {
                let (lo, hi) = ((t - 1).saturating_sub(window), (t - 1 + window).min(r.len().saturating_sub(1)));
                paid += usize::from(r.get(lo..=hi).is_some_and(|w| w.iter().any(|&v| v != 0.0)));
            }
        }
    }
    paid
}

/// R^2 of predicting feature `target` at each step from the value it has at the nearest step
/// (in `predictors`, each scaled to its range) of another demo.
fn nearest_neighbour_r2(columns: &[Vec<Vec<f64>>], predictors: &[usize], target: usize) -> f64 {
    let scaled: Vec<Vec<Vec<f64>>> = predictors
        .iter()
        .map(|&g| {
            let (lo, hi) = bounds(columns[g].iter().flatten());
            let span = if hi > lo { hi - lo } else { 1.0 };
            columns[g].iter().map(|x| x.iter().map(|v| (v - lo) / span).collect()).collect()
        })
        .collect();
    // Rows as (demo, point, value): every k-th step, at most about ESTIMATE_ROWS in all (the
    // estimate needs no more, and the search is quadratic).
    const ESTIMATE_ROWS: usize = 1000;
    let total: usize = columns[target].iter().map(Vec::len).sum();
    let stride = total.div_ceil(ESTIMATE_ROWS).max(1);
    // The predictor with the most distinct values leads the point, for the search below.
    let distinct = |g: &Vec<Vec<f64>>| {
        let mut v: Vec<f64> = g.iter().flatten().copied().collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.len()
    };
    let lead = (0..scaled.len()).max_by_key(|&k| distinct(&scaled[k])).unwrap_or(0);
    let mut rows = Vec::new();
    for (d, values) in columns[target].iter().enumerate() {
        for (t, &v) in values.iter().enumerate().step_by(stride) {
            let mut point: Vec<f64> = scaled.iter().map(|g| g[d][t]).collect();
            point.swap(0, lead);
            rows.push((d, point, v));
        }
    }
    let mean = rows.iter().map(|r| r.2).sum::<f64>() / rows.len() as f64;
    let variance = rows.iter().map(|r| (r.2 - mean).powi(2)).sum::<f64>();
    if variance <= 0.0 {
        return 1.0;
    }
    // Sorted by the first predictor, the search for each row's nearest neighbour walks out from
    // its place and stops where that coordinate alone is farther than the best found.
    rows.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]));
    let mut error = 0.0;
    for (i, (d, point, value)) in rows.iter().enumerate() {
        let mut best = (f64::INFINITY, *value);
        let mut visit = |j: usize| -> bool {
            let (e, other, v) = &rows[j];
            let gap = (other[0] - point[0]).powi(2);
            if gap > best.0 {
                return false;
            }
            if e != d {
                let dist: f64 = point.iter().zip(other).map(|(a, b)| (a - b).powi(2)).sum();
                if dist < best.0 {
                    best = (dist, *v);
                }
            }
            true
        };
        for j in i + 1..rows.len() {
            if !visit(j) {
                break;
            }
        }
        for j in (0..i).rev() {
            if !visit(j) {
                break;
            }
        }
        error += (value - best.1).powi(2);
    }
    1.0 - error / variance
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::DemoSource;
    use crate::features::FeatureTrajectory;

    /// A set of demos from per-demo rows.
    fn set(columns: &[&str], demos: &[Vec<Vec<f64>>]) -> FeatureSet {
        FeatureSet {
            names: columns.iter().map(|s| s.to_string()).collect(),
            demos: demos
                .iter()
                .enumerate()
                .map(|(i, rows)| FeatureTrajectory {
                    source: DemoSource { file: format!("d{i}").into(), episode: None },
                    len: rows.len(),
                    values: rows.concat(),
                })
                .collect(),
        }
    }

    #[test]
    fn each_rule_drops_its_kind_of_feature() {
        // Three demos walking x from 0 at their own speeds; a clock the same in all; a wobble;
        // a key flag that pays when it flips; a death flag that does not; a flag fixed by x.
        let mut demos = Vec::new();
        let mut rewards = Vec::new();
        for (d, speed) in [1.0, 1.5, 2.0].into_iter().enumerate() {
            let mut rows = Vec::new();
            let mut r = Vec::new();
            for t in 0..100 {
                let x = speed * t as f64;
                let key = f64::from(u8::from(t >= 60 + d));
                let dead = f64::from(u8::from(t == 30 + 3 * d));
                let past_half = f64::from(u8::from(x >= 50.0));
                rows.push(vec![x, 7.0, t as f64 * 0.5, ((t + d) % 2) as f64, key, dead, past_half]);
                r.push(if t == 59 + d { 100.0 } else { 0.0 });
            }
            demos.push(rows);
            rewards.push(r);
        }
        let names = ["x", "lamp", "clock", "wobble", "has_key", "dying", "past_half"];
        let s = select_features(&set(&names, &demos), Some(&rewards), &SelectParams::default()).unwrap();
        assert_eq!(s.kept, ["x", "has_key"]);
        let why = |name: &str| s.dropped.iter().find(|(n, _)| n == name).map(|(_, w)| w.clone()).unwrap();
        assert_eq!(why("lamp"), Dropped::Constant);
        assert!(matches!(why("clock"), Dropped::OwnCourse { share } if share == 1.0));
        assert!(matches!(why("wobble"), Dropped::BackAndForth { directedness } if directedness < 0.02));
        assert_eq!(why("dying"), Dropped::Unpaid { paid: 0, changes: 6 });
        assert_eq!(why("past_half"), Dropped::Unpaid { paid: 0, changes: 3 });
        // Without rewards a rare flag is not judged by pay: the death flag stays, and the flag
        // that x fixes goes by rule 5 (x and has_key, as directed as it, come first by column).
        let s = select_features(&set(&names, &demos), None, &SelectParams::default()).unwrap();
        assert_eq!(s.kept, ["x", "has_key", "dying"]);
        let past_half = s.dropped.iter().find(|(n, _)| n == "past_half").map(|(_, w)| w.clone()).unwrap();
        assert!(
            matches!(past_half, Dropped::Determined { ref by, r2 } if by == &["x", "has_key"] && r2 > 0.9),
            "{past_half}"
        );
    }

    #[test]
    fn nothing_left_is_an_error_that_says_why() {
        let demos = vec![vec![vec![1.0]; 10], vec![vec![1.0]; 10]];
        let err = select_features(&set(&["c"], &demos), None, &SelectParams::default()).unwrap_err().to_string();
        assert!(err.contains("c: constant") && err.contains("--features"), "{err}");
    }
}
