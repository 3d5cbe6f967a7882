"""Tasks on the bundled table scenes, by robosuite's names."""

from mjteleop.tasks.lift import Lift
from mjteleop.tasks.stack import Stack
from mjteleop.tasks.task import Task, TaskParams

TASKS: dict[str, type[Task]] = {"lift": Lift, "stack": Stack}

__all__ = ["TASKS", "Lift", "Stack", "Task", "TaskParams"]
