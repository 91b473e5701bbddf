//! NSGA-II's ranking: constraint domination, the fast non-dominated sort and the crowding
//! distance (Deb, Pratap, Agarwal & Meyarivan, "A fast and elitist multiobjective genetic
//! algorithm: NSGA-II", IEEE TEC 6(2), 2002, §III.A, §III.B and §VI).
//!
//! **Constraint domination** (§VI, Definition 1): `i` dominates `j` if `i` is feasible and `j` is
//! not; or both are infeasible and `i`'s violation is smaller; or both are feasible and `i`
//! Pareto-dominates `j` (no objective worse, one better; all minimised).
//!
//! **Fast non-dominated sort** (§III.A): for every point, the count of points dominating it and
//! the set it dominates; front 0 is the points with count 0; removing a front decrements the
//! counts of what it dominates; `O(M·N²)` comparisons for `N` points and `M` objectives.
//!
//! **Crowding distance** (§III.B): in one front, per objective `m` sorted ascending, the two
//! extreme points get `+∞` and an interior point `k` adds
//! `(f_m[k+1] − f_m[k−1]) / (f_m,max − f_m,min)`; an objective constant over the front adds
//! nothing.
//!
//! # Limitations
//! `O(M·N²)` time and `O(N²)` memory for the domination sets: fine for populations of hundreds,
//! slow for tens of thousands. Ties are broken by index, so the result is deterministic.

use crate::optimize::{Evaluation, Individual};

/// Deb's constraint domination of `a` over `b` (module doc).
pub fn constraint_dominates(a: &Evaluation, b: &Evaluation) -> bool {
    match (a.is_feasible(), b.is_feasible()) {
        (true, false) => true,
        (false, true) => false,
        (false, false) => a.violation < b.violation,
        (true, true) => pareto_dominates(&a.objectives, &b.objectives),
    }
}

/// Whether `a` Pareto-dominates `b` (minimisation): no component worse and one better.
pub(crate) fn pareto_dominates(a: &[f64], b: &[f64]) -> bool {
    let mut better = false;
    for (x, y) in a.iter().zip(b) {
        if x > y {
            return false;
        }
        if x < y {
            better = true;
        }
    }
    better
}

/// The fronts of `evals` under constraint domination: front 0 first, each a list of indices in
/// ascending order; every index appears in exactly one front.
pub fn fast_non_dominated_sort(evals: &[&Evaluation]) -> Vec<Vec<usize>> {
    let n = evals.len();
    let mut dominated_by_count = vec![0usize; n];
    let mut dominates: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in (i + 1)..n {
            if constraint_dominates(evals[i], evals[j]) {
                dominates[i].push(j);
                dominated_by_count[j] += 1;
            } else if constraint_dominates(evals[j], evals[i]) {
                dominates[j].push(i);
                dominated_by_count[i] += 1;
            }
        }
    }
    let mut fronts = Vec::new();
    let mut current: Vec<usize> = (0..n).filter(|&i| dominated_by_count[i] == 0).collect();
    while !current.is_empty() {
        let mut next = Vec::new();
        for &i in &current {
            for &j in &dominates[i] {
                dominated_by_count[j] -= 1;
                if dominated_by_count[j] == 0 {
                    next.push(j);
                }
            }
        }
        next.sort_unstable();
        fronts.push(std::mem::take(&mut current));
        current = next;
    }
    fronts
}

/// The crowding distance of each member of one front (`front` indexes `objectives`), in the
/// order of `front`.
pub fn crowding_distance(objectives: &[&[f64]], front: &[usize]) -> Vec<f64> {
    let n = front.len();
    let mut distance = vec![0.0; n];
    if n == 0 {
        return distance;
    }
    let columns: Vec<Vec<f64>> = (0..objectives[front[0]].len())
        .map(|m| front.iter().map(|&i| objectives[i][m]).collect())
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    for column in &columns {
        let value = |k: usize| column[k];
        // Stable sort: equal values keep index order (determinism).
        order.sort_by(|&a, &b| value(a).total_cmp(&value(b)));
        let (lo, hi) = (value(order[0]), value(order[n - 1]));
        distance[order[0]] = f64::INFINITY;
        distance[order[n - 1]] = f64::INFINITY;
        let span = hi - lo;
        if span <= 0.0 {
            continue;
        }
        for w in order.windows(3) {
            distance[w[1]] += (value(w[2]) - value(w[0])) / span;
        }
    }
    distance
}

/// The indices (ascending) of the feasible points of `points` that no other point
/// constraint-dominates: the feasible rank-0 set. Empty if no point is feasible.
pub fn non_dominated(points: &[Individual]) -> Vec<usize> {
    let evals: Vec<&Evaluation> = points.iter().map(|p| &p.evaluation).collect();
    let fronts = fast_non_dominated_sort(&evals);
    fronts.first().map_or_else(Vec::new, |f| {
        f.iter()
            .copied()
            .filter(|&i| evals[i].is_feasible())
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::{constraint_dominates, crowding_distance, fast_non_dominated_sort};
    use crate::optimize::Evaluation;

    fn ev(f: &[f64], v: f64) -> Evaluation {
        Evaluation {
            objectives: f.to_vec(),
            violation: v,
        }
    }

    /// Hand-ranked set: (1,4), (2,2), (4,1) are mutually non-dominated; (3,3) is dominated by
    /// (2,2) only; (5,5) by all four; an infeasible point ranks below every feasible one.
    #[test]
    fn fronts_of_a_hand_ranked_set() {
        let pts = [
            ev(&[5.0, 5.0], 0.0),
            ev(&[1.0, 4.0], 0.0),
            ev(&[3.0, 3.0], 0.0),
            ev(&[2.0, 2.0], 0.0),
            ev(&[4.0, 1.0], 0.0),
            ev(&[0.0, 0.0], 0.5),
        ];
        let refs: Vec<&Evaluation> = pts.iter().collect();
        let fronts = fast_non_dominated_sort(&refs);
        assert_eq!(fronts, vec![vec![1, 3, 4], vec![2], vec![0], vec![5]]);
        assert!(constraint_dominates(&pts[0], &pts[5]));
        assert!(constraint_dominates(&ev(&[9.0], 0.1), &ev(&[0.0], 0.2)));
    }

    /// Front (0,3), (1,1), (3,0) on spans 3 and 3: the middle point's distance is
    /// (3−0)/3 + (3−0)/3 = 2; the extremes are infinite.
    #[test]
    fn crowding_of_three_points() {
        let f: [&[f64]; 3] = [&[0.0, 3.0], &[1.0, 1.0], &[3.0, 0.0]];
        let d = crowding_distance(&f, &[0, 1, 2]);
        assert!(d[0].is_infinite() && d[2].is_infinite());
        assert!((d[1] - 2.0).abs() < 1e-15, "{}", d[1]);
    }
}
