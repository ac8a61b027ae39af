//! Velocity commands: legged_gym's command sampling (without its heading mode: the yaw rate is
//! commanded directly), and the tracking errors that a task's metrics report against them.

use crate::TaskError;
use crate::quadruped::BaseState;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Command sampling (`[task.commands]`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CommandConfig {
    /// Uniform ranges, m/s and rad/s (legged_gym: [−1, 1] each).
    pub lin_vel_x: [f64; 2],
    pub lin_vel_y: [f64; 2],
    pub ang_vel_yaw: [f64; 2],
    /// Seconds between resamplings (legged_gym 10).
    pub resample_s: f64,
    /// Planar commands with ‖(vx, vy)‖ at or below this are zeroed (legged_gym 0.2).
    pub zero_below: f64,
}

impl Default for CommandConfig {
    fn default() -> Self {
        Self {
            lin_vel_x: [-1.0, 1.0],
            lin_vel_y: [-1.0, 1.0],
            ang_vel_yaw: [-1.0, 1.0],
            resample_s: 10.0,
            zero_below: 0.2,
        }
    }
}

impl CommandConfig {
    /// Each range ordered, and a positive resampling interval.
    pub fn validate(&self, task: &'static str) -> Result<(), TaskError> {
        let config = |reason: String| TaskError::Config { task, reason };
        for (name, [lo, hi]) in
            [("lin_vel_x", self.lin_vel_x), ("lin_vel_y", self.lin_vel_y), ("ang_vel_yaw", self.ang_vel_yaw)]
        {
            if lo > hi {
                return Err(config(format!("task.commands.{name} = [{lo}, {hi}] must have lo <= hi")));
            }
        }
        if self.resample_s <= 0.0 {
            return Err(config("task.commands.resample_s must be positive".into()));
        }
        Ok(())
    }

    /// A command (vx, vy, yaw rate) from the ranges, with small planar ones zeroed.
    pub fn sample(&self, rng: &mut impl Rng) -> [f64; 3] {
        let mut u = |[lo, hi]: [f64; 2]| if lo == hi { lo } else { rng.random_range(lo..hi) };
        let mut cmd = [u(self.lin_vel_x), u(self.lin_vel_y), u(self.ang_vel_yaw)];
        if cmd[0].hypot(cmd[1]) <= self.zero_below {
            cmd[0] = 0.0;
            cmd[1] = 0.0;
        }
        cmd
    }
}

/// Sums of |v − cmd| (x, y, yaw rate) over the steps tracked so far, and their count.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TrackingErrors {
    sum: [f64; 3],
    steps: usize,
}

impl TrackingErrors {
    pub fn add(&mut self, base: &BaseState, cmd: [f64; 3]) {
        self.sum[0] += (base.lin_vel[0] - cmd[0]).abs();
        self.sum[1] += (base.lin_vel[1] - cmd[1]).abs();
        self.sum[2] += (base.ang_vel[2] - cmd[2]).abs();
        self.steps += 1;
    }

    /// The mean errors as `vx_error`, `vy_error`, `yaw_rate_error` (NaN before any tracked step).
    pub fn metrics(&self) -> [(&'static str, f64); 3] {
        let mean = |i: usize| if self.steps == 0 { f64::NAN } else { self.sum[i] / self.steps as f64 };
        [("vx_error", mean(0)), ("vy_error", mean(1)), ("yaw_rate_error", mean(2))]
    }
}
