//! The stiff servo model's step: the nearest closed shape to the goals
//! (`shape.rs`), then the rigid motion the floor lets it make
//! (`friction.rs`).

use nalgebra::Point2;

use super::friction::Law;
use super::{sample_points, Body, StepReport};

impl Body {
    /// One stiff step towards `goal_buf` under friction `law`; goal changes
    /// larger than `max_goal_step` are subdivided with linearly interpolated
    /// goals.
    pub(super) fn stiff_step<L: Law>(&mut self, law: &L) -> StepReport {
        let n = self.n;
        let l = self.cfg.link_length;
        if !self.have_last_goal {
            self.last_goal.copy_from_slice(&self.theta);
        }
        let mut dmax: f64 = 0.0;
        for i in 0..n {
            dmax = dmax.max((self.goal_buf[i] - self.last_goal[i]).abs());
        }
        let subs = ((dmax / self.cfg.max_goal_step).ceil() as usize).clamp(1, 10_000);
        let mut rep = StepReport {
            substeps: subs,
            ..Default::default()
        };
        for s in 1..=subs {
            let f = s as f64 / subs as f64;
            for i in 0..n {
                self.sub_goal[i] = self.last_goal[i] + f * (self.goal_buf[i] - self.last_goal[i]);
            }
            let (it, res) =
                self.proj
                    .project(&mut self.theta, &self.sub_goal, &self.inv_w, l, 1e-13, 30);
            rep.closure_residual = res;
            rep.iterations = rep.iterations.max(it);
            // The projector's last forward kinematics is the new shape (unit links).
            for (q, p) in self.local.iter_mut().zip(self.proj.points()) {
                *q = [l * p[0], l * p[1]];
            }
            // Friction sample points of the new shape (local) and of the
            // previous world shape (the closing link ends at joint 0).
            sample_points(&self.local[..n], &self.frac, &mut self.samp_local);
            sample_points(&self.pos, &self.frac, &mut self.samp_world);
            let (motion, it) = law.rigid_motion(&self.samp_local, &self.samp_world, &mut self.irls);
            rep.iterations = rep.iterations.max(it);
            for (p, &q) in self.pos.iter_mut().zip(&self.local[..n]) {
                *p = motion * Point2::from(q);
            }
        }
        rep
    }
}
