//! Wall time per phase of the timestep, for `summary.json`: a mark at each boundary of the
//! chained [`StepSystems`] adds the time since the last mark to the phase that just ended.
//! The marks read the clock eleven times a step (some 0.3 µs) and change no simulated bit.

use std::time::Instant;

use bevy_ecs::prelude::*;

use crate::schedule::StepSystems;

/// Wall seconds this process spent in each phase of the step, summed over the steps run, a
/// resource. Time between steps (the runner's checks and thermo rows) is in no phase.
#[derive(Resource, Clone, Debug, Default)]
pub struct PhaseTimes {
    /// Seconds per phase, in [`StepSystems::ALL`] order, s.
    pub seconds: [f64; StepSystems::ALL.len()],
    last: Option<Instant>,
}

impl PhaseTimes {
    /// Each phase's name (`Force`, ...) and seconds, in timestep order.
    pub fn named(&self) -> impl Iterator<Item = (String, f64)> + '_ {
        (StepSystems::ALL.iter())
            .zip(self.seconds)
            .map(|(p, s)| (format!("{p:?}"), s))
    }

    /// Starts the clock (`ended` is `None`) or adds the time since the last mark to phase
    /// `ended`.
    fn mark(&mut self, ended: Option<usize>) {
        let now = Instant::now();
        if let (Some(k), Some(last)) = (ended, self.last) {
            self.seconds[k] += (now - last).as_secs_f64();
        }
        self.last = Some(now);
    }
}

/// The mark before phase `K` (`K` = 0 starts the step; `K` = 10 follows the last phase).
fn mark<const K: usize>(mut times: ResMut<PhaseTimes>) {
    times.mark(K.checked_sub(1));
}

/// Adds the marks to the step schedule: one before each phase, one after the last, chained.
pub(crate) fn add_phase_marks(schedule: &mut Schedule) {
    use StepSystems as S;
    schedule.add_systems(
        (
            mark::<0>.before(S::First),
            mark::<1>.after(S::First).before(S::InitialIntegrate),
            mark::<2>
                .after(S::InitialIntegrate)
                .before(S::PostIntegrate),
            mark::<3>.after(S::PostIntegrate).before(S::Neighbor),
            mark::<4>.after(S::Neighbor).before(S::Force),
            mark::<5>.after(S::Force).before(S::PostForce),
            mark::<6>.after(S::PostForce).before(S::FinalIntegrate),
            mark::<7>.after(S::FinalIntegrate).before(S::Measure),
            mark::<8>.after(S::Measure).before(S::Output),
            mark::<9>.after(S::Output).before(S::Last),
            mark::<10>.after(S::Last),
        )
            .chain(),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Time spent in a phase lands in that phase and in no other.
    #[test]
    fn a_slow_phase_is_charged_to_itself() {
        let mut world = World::new();
        world.init_resource::<PhaseTimes>();
        let mut schedule = crate::schedule::new_step_schedule();
        let sleep = || std::thread::sleep(std::time::Duration::from_millis(20));
        schedule.add_systems(sleep.in_set(StepSystems::Force));
        schedule.run(&mut world);
        schedule.run(&mut world);
        let times = world.resource::<PhaseTimes>();
        let force = StepSystems::ALL
            .iter()
            .position(|p| *p == StepSystems::Force)
            .unwrap();
        assert!(times.seconds[force] >= 0.040, "{:?}", times.seconds);
        let others: f64 = (times.seconds.iter().enumerate())
            .filter(|(k, _)| *k != force)
            .map(|(_, s)| s)
            .sum();
        assert!(others < 0.010, "{:?}", times.seconds);
    }
}
