//! Formation morphing (Section III-C): which shape to take, and the transition to it.
//!
//! When any robot sees an obstacle within R_avoid, every robot reruns the FP assignment for
//! every allowed shape (the same bids serve all agents, so all get the same totals). The shape
//! with the lowest total d_error wins, but only if the current shape costs more than K_morph
//! times as much (hysteresis) and no morph happened in the last T_morph (the morph timer): two
//! shapes of nearly equal cost do not make the formation flap. Once no robot sees an obstacle
//! within R_scan the formation morphs back to its starting shape (the paper's "regenerate the
//! original formation"), the morph timer applying.
//!
//! The transition is atomic: at one step every agent switches from the old assignment to the
//! new one. Both are graphs in which every FP's LLs are earlier FPs, the FL keeps FP 0, and each
//! new FP went to a robot that could see one of its new LLs, so every robot is connected to the
//! FL before, during and after the change.

use nalgebra::DMatrix;
use shared_types::params::Params;
use shared_types::shape::ShapeKind;

/// The shape to morph to, if any: `totals` are the total d_error of each shape's assignment
/// (every shape that could be fully assigned), `current` the shape now.
pub fn choose(
    current: ShapeKind,
    totals: &[(ShapeKind, f64)],
    t_s: f64,
    last_morph_s: Option<f64>,
    p: &Params,
) -> Option<ShapeKind> {
    if last_morph_s.is_some_and(|m| t_s - m < p.t_morph_s) {
        return None;
    }
    let best = totals
        .iter()
        .filter(|(_, c)| c.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))?;
    if best.0 == current {
        return None;
    }
    let now = totals.iter().find(|(k, _)| *k == current).map(|(_, c)| *c);
    // A current shape that could not be assigned at all costs more than anything.
    let now = now.filter(|c| c.is_finite()).unwrap_or(f64::INFINITY);
    (now > p.k_morph * best.1).then_some(best.0)
}

/// Whether every robot of an adjacency matrix (`A[(i, j)] = 1`: i follows j) has a path to
/// the FL `fl`, among the robots `members`.
pub fn connected_to_leader(adjacency: &DMatrix<u8>, fl: usize, members: &[usize]) -> bool {
    let n = adjacency.nrows();
    let mut reached = vec![false; n];
    if fl >= n {
        return false;
    }
    reached[fl] = true;
    // A follower is reached once any of its LLs is; n passes reach every chain.
    for _ in 0..n {
        for &i in members {
            if !reached[i] && (0..n).any(|j| adjacency[(i, j)] == 1 && reached[j]) {
                reached[i] = true;
            }
        }
    }
    members.iter().all(|&i| reached[i])
}

/// The transition matrix of a morph: `T[(old_fp, new_fp)] = 1` when one robot moves from
/// `old_fp` to `new_fp`.
pub fn transition_matrix(
    old_robot_of_fp: &[Option<usize>],
    new_robot_of_fp: &[Option<usize>],
) -> DMatrix<u8> {
    let mut t = DMatrix::zeros(old_robot_of_fp.len(), new_robot_of_fp.len());
    for (a, r) in old_robot_of_fp.iter().enumerate() {
        if let Some(b) = new_robot_of_fp.iter().position(|x| x.is_some() && x == r) {
            t[(a, b)] = 1;
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use ShapeKind::*;

    #[test]
    fn takes_a_clearly_cheaper_shape() {
        let p = Params::default();
        let totals = [(Line, 0.1), (Equilateral, 0.4), (Right, 0.5)];
        assert_eq!(choose(Equilateral, &totals, 10.0, None, &p), Some(Line));
    }

    #[test]
    fn nearly_equal_costs_do_not_flap() {
        let p = Params::default();
        // 0.30 vs 0.28: the current shape is not K_morph = 1.5 times worse.
        let a = [(Line, 0.28), (Equilateral, 0.30)];
        let b = [(Line, 0.30), (Equilateral, 0.28)];
        let mut shape = Equilateral;
        let mut morphs = 0;
        for k in 0..100 {
            let totals = if k % 2 == 0 { &a } else { &b };
            if let Some(s) = choose(shape, totals, k as f64 * 0.02, None, &p) {
                shape = s;
                morphs += 1;
            }
        }
        assert_eq!(morphs, 0);
    }

    #[test]
    fn the_morph_timer_blocks_a_second_morph() {
        let p = Params::default();
        let to_line = [(Line, 0.1), (Equilateral, 0.4)];
        assert_eq!(choose(Equilateral, &to_line, 10.3, Some(10.0), &p), None);
        assert_eq!(
            choose(Equilateral, &to_line, 10.5, Some(10.0), &p),
            Some(Line)
        );
    }

    #[test]
    fn a_shape_that_cannot_be_assigned_is_left() {
        let p = Params::default();
        let totals = [(Line, 0.2)];
        assert_eq!(choose(Right, &totals, 1.0, None, &p), Some(Line));
        assert_eq!(choose(Right, &[], 1.0, None, &p), None);
    }

    #[test]
    fn connectivity_and_transition() {
        // Robot 0 leads; 1 follows 0; 2 follows 0 and 1.
        let mut a = DMatrix::zeros(3, 3);
        a[(1, 0)] = 1;
        a[(2, 0)] = 1;
        a[(2, 1)] = 1;
        assert!(connected_to_leader(&a, 0, &[0, 1, 2]));
        // A cycle between 1 and 2 with no edge to the FL is not connected.
        let mut c = DMatrix::zeros(3, 3);
        c[(1, 2)] = 1;
        c[(2, 1)] = 1;
        assert!(!connected_to_leader(&c, 0, &[0, 1, 2]));
        let t = transition_matrix(&[Some(0), Some(1), Some(2)], &[Some(0), Some(2), Some(1)]);
        assert_eq!((t[(0, 0)], t[(1, 2)], t[(2, 1)], t.sum()), (1, 1, 1, 3));
    }
}
