//! Weighted k-means (k-means++ seeding, Lloyd iterations): the seeded initialisation of the
//! variational mixture, as sklearn's `init_params="kmeans"` does it.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::points::Points;

/// Clusters `points` into at most `k` groups and returns each point's group.
///
/// Seeding is greedy k-means++ (2 + ln k candidates per centre, the best kept), then Lloyd
/// iterations until no centre moves more than `1e-4` of the data's variance, or 300 iterations.
pub fn kmeans_labels(points: &Points, k: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let (n, d) = (points.len(), points.dim());
    let k = k.min(n).max(1);
    let mut centres = seed_plus_plus(points, k, rng);
    let mut labels = vec![0usize; n];
    let tol = 1e-4 * points.total_variance().max(f64::MIN_POSITIVE);
    for _ in 0..300 {
        for (i, label) in labels.iter_mut().enumerate() {
            *label = nearest(points.row(i), &centres, d).0;
        }
        let mut sums = vec![0.0; k * d];
        let mut mass = vec![0.0; k];
        for (i, &label) in labels.iter().enumerate() {
            let w = points.weight(i);
            mass[label] += w;
            for (s, x) in sums[label * d..(label + 1) * d].iter_mut().zip(points.row(i)) {
                *s += w * x;
            }
        }
        let mut shift = 0.0f64;
        for c in 0..k {
            if mass[c] <= 0.0 {
                continue; // an empty cluster keeps its centre
            }
            let mut moved = 0.0;
            for j in 0..d {
                let new = sums[c * d + j] / mass[c];
                moved += (new - centres[c * d + j]).powi(2);
                centres[c * d + j] = new;
            }
            shift = shift.max(moved);
        }
        if shift <= tol {
            break;
        }
    }
    for (i, label) in labels.iter_mut().enumerate() {
        *label = nearest(points.row(i), &centres, d).0;
    }
    labels
}

fn seed_plus_plus(points: &Points, k: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let (n, d) = (points.len(), points.dim());
    let trials = 2 + (k as f64).ln() as usize;
    let mut centres = Vec::with_capacity(k * d);
    let first = sample_weighted(rng, n, |i| points.weight(i));
    centres.extend_from_slice(points.row(first));
    let mut closest: Vec<f64> = (0..n).map(|i| sq_dist(points.row(i), points.row(first))).collect();
    while centres.len() < k * d {
        let potential: f64 = (0..n).map(|i| points.weight(i) * closest[i]).sum();
        if potential <= 0.0 {
            // Fewer distinct points than k: repeat the first centre; those clusters stay empty.
            centres.extend_from_slice(points.row(first));
            continue;
        }
        let mut best: Option<(f64, usize)> = None;
        for _ in 0..trials {
            let cand = sample_weighted(rng, n, |i| points.weight(i) * closest[i]);
            let pot: f64 =
                (0..n).map(|i| points.weight(i) * closest[i].min(sq_dist(points.row(i), points.row(cand)))).sum();
            if best.is_none_or(|(b, _)| pot < b) {
                best = Some((pot, cand));
            }
        }
        let cand = best.map(|(_, c)| c).unwrap_or(first);
        centres.extend_from_slice(points.row(cand));
        for (i, c) in closest.iter_mut().enumerate() {
            *c = c.min(sq_dist(points.row(i), points.row(cand)));
        }
    }
    centres
}

fn sample_weighted(rng: &mut ChaCha8Rng, n: usize, weight: impl Fn(usize) -> f64) -> usize {
    let total: f64 = (0..n).map(&weight).sum();
    let mut target = rng.gen::<f64>() * total;
    for i in 0..n {
        target -= weight(i);
        if target <= 0.0 {
            return i;
        }
    }
    n - 1
}

fn nearest(x: &[f64], centres: &[f64], d: usize) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for (c, centre) in centres.chunks_exact(d).enumerate() {
        let dist = sq_dist(x, centre);
        if dist < best.1 {
            best = (c, dist);
        }
    }
    best
}

fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn separates_two_obvious_groups() {
        let mut data = Vec::new();
        for i in 0..20 {
            data.extend_from_slice(&[i as f64 * 0.01, 0.0]);
            data.extend_from_slice(&[100.0 + i as f64 * 0.01, 50.0]);
        }
        let points = Points::new(data, 2, None);
        let labels = kmeans_labels(&points, 2, &mut ChaCha8Rng::seed_from_u64(3));
        for i in 0..20 {
            assert_eq!(labels[2 * i], labels[0]);
            assert_eq!(labels[2 * i + 1], labels[1]);
        }
        assert_ne!(labels[0], labels[1]);
    }
}
