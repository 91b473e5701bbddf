//! Reverse Cuthill–McKee ordering of a sparse matrix's symmetric pattern (George & Liu,
//! *Computer Solution of Large Sparse Positive Definite Systems*, 1981, §4.3): the ordering
//! that turns chains of states into a narrow band.

use nalgebra::DMatrix;

/// Reverse Cuthill–McKee order of the symmetric pattern of `a`: `perm[new] = old`. Each
/// connected component from a pseudo-peripheral state (repeated breadth-first searches from a
/// state of the last level, least degree first), neighbours by increasing degree.
pub fn rcm_order(a: &DMatrix<f64>) -> Vec<usize> {
    let n = a.nrows();
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in i + 1..n {
            if a[(i, j)] != 0.0 || a[(j, i)] != 0.0 {
                adj[i].push(j);
                adj[j].push(i);
            }
        }
    }
    let deg: Vec<usize> = adj.iter().map(Vec::len).collect();
    for nb in &mut adj {
        nb.sort_by_key(|&k| (deg[k], k));
    }
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    // Breadth-first levels from `s` over the unplaced states: (the order, its last level).
    let bfs = |s: usize, placed: &[bool]| -> (Vec<usize>, Vec<usize>) {
        let mut seen = placed.to_vec();
        seen[s] = true;
        let mut out = vec![s];
        let (mut start, mut last) = (0usize, vec![s]);
        while start < out.len() {
            let end = out.len();
            for k in start..end {
                for &nb in &adj[out[k]] {
                    if !seen[nb] {
                        seen[nb] = true;
                        out.push(nb);
                    }
                }
            }
            if out.len() > end {
                last = out[end..].to_vec();
            }
            start = end;
        }
        (out, last)
    };
    while order.len() < n {
        let seed = (0..n)
            .filter(|&k| !placed[k])
            .min_by_key(|&k| (deg[k], k))
            .expect("an unplaced state remains");
        // Pseudo-peripheral: move to a least-degree state of the last level while the number
        // of levels grows (a few searches at most).
        let (mut s, mut levels) = (seed, level_count(&adj, seed, &placed));
        for _ in 0..8 {
            let (_, last) = bfs(s, &placed);
            let cand = *last
                .iter()
                .min_by_key(|&&k| (deg[k], k))
                .expect("the last level is not empty");
            let l = level_count(&adj, cand, &placed);
            if l <= levels {
                break;
            }
            (s, levels) = (cand, l);
        }
        let (comp, _) = bfs(s, &placed);
        for &k in &comp {
            placed[k] = true;
        }
        order.extend(comp);
    }
    order.reverse();
    order
}

/// Number of breadth-first levels from `s` over the states not yet `placed`.
fn level_count(adj: &[Vec<usize>], s: usize, placed: &[bool]) -> usize {
    let mut seen = placed.to_vec();
    seen[s] = true;
    let mut front = vec![s];
    let mut levels = 0;
    while !front.is_empty() {
        levels += 1;
        let mut next = Vec::new();
        for &k in &front {
            for &nb in &adj[k] {
                if !seen[nb] {
                    seen[nb] = true;
                    next.push(nb);
                }
            }
        }
        front = next;
    }
    levels
}
