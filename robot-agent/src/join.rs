//! A robot added to a running formation (Section IV): it learns the formation from the
//! others' flags, finds its nearest neighbour and that neighbour's FP, and asks for a rebuild
//! from there; never from the FL's FP, so that the leadership does not change.

use glam::DVec2;
use shared_types::geometry::Pose;
use shared_types::msg::agent_to_agent::{Flags, FLAG_EVALUATING};
use shared_types::msg::agent_to_launcher::NONE;
use shared_types::shape::ShapeKind;

/// The formation as the others hold it: its shape, the robot at each FP, the epoch, the scale.
#[derive(Clone, Debug, PartialEq)]
pub struct Heard {
    pub kind: ShapeKind,
    pub robot_of_fp: Vec<usize>,
    pub epoch: u32,
    pub scale: f64,
}

/// The formation the newest flags of every other robot describe, once they agree: the same
/// epoch and shape, nobody evaluating a morph, and every FP from 0 on held by exactly one of
/// them. `None` while they do not (a rebuild or a morph under way), or before any is heard.
pub fn formation_from_flags(flags: &[Flags], me: usize) -> Option<Heard> {
    let mut newest: Vec<&Flags> = Vec::new();
    for f in flags.iter().filter(|f| f.robot as usize != me) {
        match newest.iter_mut().find(|n| n.robot == f.robot) {
            Some(n) if n.step < f.step => *n = f,
            Some(_) => {}
            None => newest.push(f),
        }
    }
    let first = newest.first()?;
    let agree = newest.iter().all(|f| {
        f.epoch == first.epoch
            && f.shape == first.shape
            && f.bits & FLAG_EVALUATING == 0
            && f.fp != NONE
    });
    if !agree {
        return None;
    }
    let kind = ShapeKind::from_code(first.shape)?;
    let mut robot_of_fp: Vec<Option<usize>> = vec![None; newest.len()];
    for f in &newest {
        let slot = robot_of_fp.get_mut(f.fp as usize)?;
        if slot.is_some() {
            return None;
        }
        *slot = Some(f.robot as usize);
    }
    let scale = first.scale as f64;
    Some(Heard {
        kind,
        robot_of_fp: robot_of_fp.into_iter().collect::<Option<Vec<_>>>()?,
        epoch: first.epoch,
        scale: if scale.is_finite() { scale } else { 1.0 },
    })
}

/// The FP to rebuild from: that of the member nearest to `own` (by the camera's markers), or,
/// if that is the FL's, of the next nearest. `None` without a member in sight of the camera.
pub fn join_fp(own: DVec2, markers: &[Option<Pose>], robot_of_fp: &[usize]) -> Option<usize> {
    let mut by_distance: Vec<(f64, usize)> = robot_of_fp
        .iter()
        .enumerate()
        .filter_map(|(fp, &r)| {
            let m = markers.get(r).copied().flatten()?;
            let d = m.p().distance(own);
            d.is_finite().then_some((d, fp))
        })
        .collect();
    by_distance.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    by_distance
        .iter()
        .map(|&(_, fp)| fp)
        .find(|&fp| fp != 0)
        .or((robot_of_fp.len() == 1).then_some(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flag(robot: u16, step: u64, fp: u16, epoch: u32) -> Flags {
        Flags {
            step,
            robot,
            fp,
            epoch,
            shape: ShapeKind::Equilateral.code(),
            scale: 0.9,
            ..Flags::default()
        }
    }

    #[test]
    fn the_formation_is_read_from_agreeing_flags() {
        let flags = [
            flag(0, 10, 0, 3),
            flag(2, 10, 1, 3),
            flag(1, 10, 2, 3),
            // An older flag of robot 2 and the newcomer's own are ignored.
            flag(2, 9, NONE, 2),
            flag(5, 10, NONE, 0),
        ];
        let h = formation_from_flags(&flags, 5).unwrap();
        assert_eq!(h.kind, ShapeKind::Equilateral);
        assert_eq!(h.robot_of_fp, vec![0, 2, 1]);
        assert_eq!(h.epoch, 3);
        assert!((h.scale - 0.9).abs() < 1e-6);
    }

    #[test]
    fn no_formation_while_they_disagree_or_rebuild() {
        let a = [flag(0, 10, 0, 3), flag(1, 10, 1, 4)];
        assert_eq!(formation_from_flags(&a, 5), None, "two epochs");
        let b = [flag(0, 10, 0, 3), flag(1, 10, NONE, 3)];
        assert_eq!(formation_from_flags(&b, 5), None, "a robot without a FP");
        let c = [flag(0, 10, 0, 3), flag(1, 10, 2, 3)];
        assert_eq!(formation_from_flags(&c, 5), None, "FP 1 empty");
        let mut d = [flag(0, 10, 0, 3), flag(1, 10, 1, 3)];
        d[1].bits = FLAG_EVALUATING;
        assert_eq!(formation_from_flags(&d, 5), None, "a morph under way");
        assert_eq!(formation_from_flags(&[], 5), None);
    }

    #[test]
    fn joins_at_the_nearest_neighbours_fp_but_never_the_fls() {
        let at = |x: f64, y: f64| Some(Pose::new(x, y, 0.0));
        // FL robot 0 at the origin (FP 0), robot 1 at FP 2, robot 2 at FP 1.
        let markers = [at(0.0, 0.0), at(-0.3, -0.2), at(-0.3, 0.2)];
        let fps = [0, 2, 1];
        assert_eq!(join_fp(DVec2::new(-0.5, 0.3), &markers, &fps), Some(1));
        assert_eq!(join_fp(DVec2::new(-0.5, -0.3), &markers, &fps), Some(2));
        // Nearest to the FL: the next nearest robot's FP.
        assert_eq!(join_fp(DVec2::new(0.2, -0.05), &markers, &fps), Some(2));
        // Only the FL: FP 1 (the newcomer becomes its first follower).
        assert_eq!(join_fp(DVec2::new(0.2, 0.0), &markers[..1], &[0]), Some(1));
        assert_eq!(join_fp(DVec2::ZERO, &[None, None, None], &fps), None);
    }
}
