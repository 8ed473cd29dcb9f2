//! The task levels of a controller: the tasks of each level, made once from
//! the settings (and the user's own tasks), and the HQP levels they fill.

use super::{ControllerError, LevelSettings};
use crate::constraints::{HardConstraints, HARD_EQUALITY_ROWS};
use crate::hqp::{HierarchicalQp, Level};
use crate::robot::{Robot, RobotData};
use crate::tasks::{build_task, FrameTask, Task, TaskContext, TaskRows};

/// A task level's tasks, in order.
pub(super) struct TaskStack {
    levels: Vec<Vec<Box<dyn Task>>>,
    /// "hard", then one name per task level (its tasks' names joined by "+").
    names: Vec<String>,
    /// (hand index, level, task) of every hand task.
    hands: Vec<(usize, usize, usize)>,
}

impl TaskStack {
    /// Makes every task of `levels` at the state `model` holds, and inserts
    /// each user task as a level of its own at its priority among the task
    /// levels (0: just below the hard level; past the end: lowest).
    pub(super) fn build(
        levels: &[LevelSettings],
        user_tasks: Vec<(usize, Box<dyn Task>)>,
        robot: &Robot,
        model: &RobotData,
    ) -> Result<TaskStack, ControllerError> {
        // Each task with the hand it drives, if it is a hand task.
        type Slot = (Box<dyn Task>, Option<usize>);
        let mut built: Vec<Vec<Slot>> = Vec::with_capacity(levels.len() + user_tasks.len());
        for (l, level) in levels.iter().enumerate() {
            let mut tasks = Vec::with_capacity(level.tasks.len());
            for (t, settings) in level.tasks.iter().enumerate() {
                let task = build_task(settings, robot, model).map_err(|source| ControllerError::Task { level: l, task: t, source })?;
                tasks.push((task.task, task.hand));
            }
            built.push(tasks);
        }
        for (priority, task) in user_tasks {
            let at = priority.min(built.len());
            built.insert(at, vec![(task, None)]);
        }
        let mut hands = Vec::new();
        for (l, level) in built.iter().enumerate() {
            for (t, (_, hand)) in level.iter().enumerate() {
                if let Some(hand) = hand {
                    hands.push((*hand, l, t));
                }
            }
        }
        let levels: Vec<Vec<Box<dyn Task>>> = built.into_iter().map(|level| level.into_iter().map(|(task, _)| task).collect()).collect();
        let mut names = vec!["hard".to_string()];
        names.extend(levels.iter().map(|tasks| tasks.iter().map(|t| t.name()).collect::<Vec<_>>().join("+")));
        Ok(TaskStack { levels, names, hands })
    }

    /// The HQP over x = (v̇, f): the hard level, then one level per task level.
    pub(super) fn solver(&self, robot: &Robot, settings: crate::hqp::HqpSettings) -> Result<HierarchicalQp, ControllerError> {
        let n = HardConstraints::variable_count(robot.model.nv());
        let mut levels = vec![Level::new("hard", n, HARD_EQUALITY_ROWS, HardConstraints::inequality_rows(robot))];
        for (tasks, name) in self.levels.iter().zip(&self.names[1..]) {
            let equality = tasks.iter().map(|t| t.equality_rows()).sum();
            let inequality = tasks.iter().map(|t| t.inequality_rows()).sum();
            levels.push(Level::new(name.clone(), n, equality, inequality));
        }
        Ok(HierarchicalQp::new(n, levels, settings)?)
    }

    /// Every task overwrites its rows of its level (HQP level `l + 1`).
    pub(super) fn fill(&mut self, context: &TaskContext, hqp: &mut HierarchicalQp) {
        let nv = context.model.velocity.len();
        for (l, tasks) in self.levels.iter_mut().enumerate() {
            let level = hqp.level_mut(l + 1);
            let (mut equality, mut inequality) = (0, 0);
            for task in tasks.iter_mut() {
                let mut rows = TaskRows::new(level, equality, inequality, nv);
                task.compute(context, &mut rows);
                equality += task.equality_rows();
                inequality += task.inequality_rows();
            }
        }
    }

    pub(super) fn names(&self) -> &[String] {
        &self.names
    }

    /// The task of hand `hand` (index into `Robot::hands`), if the stack has one.
    pub(super) fn hand_task(&self, hand: usize) -> Option<&dyn Task> {
        let &(_, l, t) = self.hands.iter().find(|(h, _, _)| *h == hand)?;
        Some(self.levels[l][t].as_ref())
    }

    /// The hand task of hand `hand`, as the frame task it was made as.
    pub(super) fn hand_task_mut(&mut self, hand: usize) -> Option<&mut FrameTask> {
        let &(_, l, t) = self.hands.iter().find(|(h, _, _)| *h == hand)?;
        let task: &mut dyn std::any::Any = self.levels[l][t].as_mut();
        task.downcast_mut::<FrameTask>()
    }

    /// Every task's name and error norm, by level.
    pub(super) fn errors(&self) -> impl Iterator<Item = (&str, f64)> {
        self.levels.iter().flatten().map(|t| (t.name(), t.error_norm()))
    }
}
