//! Factor identification: features whose change times co-occur form one factor.
//!
//! The rule (the paper's "only a subset of features changes at any given time", made concrete):
//! 1. Feature f *changes* at step t when |f(t) - f(t-1)| > 1e-9 * max(1, |f(t-1)|).
//! 2. Its *activity* is the set of steps within `window` steps of a change (so x and y count as
//!    moving together when a walk along x alternates with a climb along y).
//! 3. Two features co-occur with score = |A_f ∩ A_g| / |A_f ∪ A_g| (Jaccard), pooled over all
//!    demonstrations.
//! 4. Features are linked when the score is at least `threshold`; factors are the connected
//!    groups (single linkage), in the order of their first feature.
//!
//! Defaults: window 5 steps, threshold 0.5. A binary flag that flips once in a 300-step demo is
//! active on 11 steps and scores about 0.04 against a position that moves all the time.

use super::{Factor, FeatureSet};
use crate::error::{Error, Result};

/// Parameters of factor identification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FactorParams {
    /// Half-width, in steps, of the activity around each change.
    pub window: usize,
    /// Least co-occurrence score (Jaccard of activities) that puts two features in one factor.
    pub threshold: f64,
}

impl Default for FactorParams {
    fn default() -> Self {
        FactorParams { window: 5, threshold: 0.5 }
    }
}

impl FactorParams {
    /// Checks the parameters.
    pub fn check(&self) -> Result<()> {
        if !(self.threshold > 0.0 && self.threshold <= 1.0) {
            return Err(Error::parameter("--cooccur-threshold", format!("must be in (0, 1], got {}", self.threshold)));
        }
        Ok(())
    }
}

/// Groups the features of `set` into factors by co-occurrence of their changes.
pub fn identify_factors(set: &FeatureSet, params: &FactorParams) -> Result<Vec<Factor>> {
    params.check()?;
    let p = set.names.len();
    let activity: Vec<Vec<Vec<bool>>> =
        set.demos.iter().map(|d| (0..p).map(|f| activity(&column(d, f, p), params.window)).collect()).collect();
    let score = |f: usize, g: usize| {
        let (mut both, mut either) = (0usize, 0usize);
        for demo in &activity {
            for (a, b) in demo[f].iter().zip(&demo[g]) {
                both += usize::from(*a && *b);
                either += usize::from(*a || *b);
            }
        }
        if either == 0 {
            0.0
        } else {
            both as f64 / either as f64
        }
    };
    // Union-find over features.
    let mut parent: Vec<usize> = (0..p).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for f in 0..p {
        for g in f + 1..p {
            if score(f, g) >= params.threshold {
                let (rf, rg) = (root(&mut parent, f), root(&mut parent, g));
                parent[rf.max(rg)] = rf.min(rg);
            }
        }
    }
    let mut groups: Vec<(usize, Vec<String>)> = Vec::new();
    for f in 0..p {
        let r = root(&mut parent, f);
        match groups.iter_mut().find(|(g, _)| *g == r) {
            Some((_, names)) => names.push(set.names[f].clone()),
            None => groups.push((r, vec![set.names[f].clone()])),
        }
    }
    Ok(groups.into_iter().map(|(_, features)| Factor { name: features.join("+"), features }).collect())
}

fn column(d: &super::FeatureTrajectory, f: usize, p: usize) -> Vec<f64> {
    (0..d.len).map(|t| d.at(t, f, p)).collect()
}

/// Rule 1 of the module doc: `b` is a change from `a` (relative to |a|, at least 1e-9).
pub(super) fn changed(a: f64, b: f64) -> bool {
    (b - a).abs() > 1e-9 * a.abs().max(1.0)
}

/// Steps within `window` of a change of `x`.
fn activity(x: &[f64], window: usize) -> Vec<bool> {
    let mut active = vec![false; x.len()];
    for t in 1..x.len() {
        if changed(x[t - 1], x[t]) {
            let lo = t.saturating_sub(window);
            let hi = (t + window).min(x.len() - 1);
            active[lo..=hi].iter_mut().for_each(|a| *a = true);
        }
    }
    active
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::DemoSource;
    use crate::features::FeatureTrajectory;

    fn set(columns: &[&str], rows: &[Vec<f64>]) -> FeatureSet {
        FeatureSet {
            names: columns.iter().map(|s| s.to_string()).collect(),
            demos: vec![FeatureTrajectory {
                source: DemoSource { file: "d".into(), episode: None },
                len: rows.len(),
                values: rows.concat(),
            }],
        }
    }

    #[test]
    fn alternating_axes_group_and_a_rare_flag_stays_alone() {
        // x moves for 10 steps, then y for 10, alternately; the flag flips once.
        let mut rows = Vec::new();
        let (mut x, mut y) = (0.0, 0.0);
        for t in 0..200 {
            if (t / 10) % 2 == 0 {
                x += 1.0
            } else {
                y += 1.0
            }
            rows.push(vec![x, y, if t >= 120 { 1.0 } else { 0.0 }]);
        }
        let factors = identify_factors(&set(&["x", "y", "flag"], &rows), &FactorParams::default()).unwrap();
        assert_eq!(factors.len(), 2);
        assert_eq!(factors[0].features, ["x", "y"]);
        assert_eq!(factors[0].name, "x+y");
        assert_eq!(factors[1].features, ["flag"]);
    }

    #[test]
    fn flags_that_flip_together_form_one_factor() {
        let rows: Vec<Vec<f64>> =
            (0..100).map(|t| vec![t as f64, f64::from(u8::from(t >= 50)), f64::from(u8::from(t >= 50))]).collect();
        let factors = identify_factors(&set(&["x", "a", "b"], &rows), &FactorParams::default()).unwrap();
        assert_eq!(factors.iter().map(|f| f.features.clone()).collect::<Vec<_>>(), vec![vec!["x"], vec!["a", "b"]]);
    }
}
