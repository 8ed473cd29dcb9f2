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
    /// (priority asked for, level) of every user task, by level.
    user: Vec<(usize, usize)>,
}

impl TaskStack {
    /// Makes every task of `levels` at the state `model` holds.
    pub(super) fn build(levels: &[LevelSettings], robot: &Robot, model: &RobotData) -> Result<TaskStack, ControllerError> {
        let mut stack = TaskStack { levels: Vec::with_capacity(levels.len()), names: Vec::new(), hands: Vec::new(), user: Vec::new() };
        for (l, level) in levels.iter().enumerate() {
            let mut tasks = Vec::with_capacity(level.tasks.len());
            for (t, settings) in level.tasks.iter().enumerate() {
                let task = build_task(settings, robot, model).map_err(|source| ControllerError::Task { level: l, task: t, source })?;
                if let Some(hand) = task.hand {
                    stack.hands.push((hand, l, t));
                }
                tasks.push(task.task);
            }
            stack.levels.push(tasks);
        }
        stack.name_levels();
        Ok(stack)
    }

    /// Inserts each user task as a level of its own at its priority among
    /// the task levels (0: just below the hard level; past the end: lowest).
    pub(super) fn insert_user_tasks(&mut self, tasks: Vec<(usize, Box<dyn Task>)>) {
        for (priority, task) in tasks {
            let at = priority.min(self.levels.len());
            self.levels.insert(at, vec![task]);
            for level in self.user.iter_mut().map(|(_, level)| level).chain(self.hands.iter_mut().map(|(_, level, _)| level)) {
                if *level >= at {
                    *level += 1;
                }
            }
            self.user.push((priority, at));
        }
        self.user.sort_by_key(|&(_, level)| level);
        self.name_levels();
    }

    /// Takes the user tasks out, each with the level it held, lowest level
    /// first: inserting them again as they come rebuilds the same levels.
    pub(super) fn take_user_tasks(&mut self) -> Vec<(usize, Box<dyn Task>)> {
        let mut taken = Vec::with_capacity(self.user.len());
        for (_, at) in std::mem::take(&mut self.user).into_iter().rev() {
            let mut tasks = self.levels.remove(at);
            for (_, level, _) in self.hands.iter_mut().filter(|(_, level, _)| *level > at) {
                *level -= 1;
            }
            if let Some(task) = tasks.pop() {
                taken.push((at, task));
            }
        }
        taken.reverse();
        self.name_levels();
        taken
    }

    fn name_levels(&mut self) {
        self.names = vec!["hard".to_string()];
        self.names.extend(self.levels.iter().map(|tasks| tasks.iter().map(|t| t.name()).collect::<Vec<_>>().join("+")));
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
