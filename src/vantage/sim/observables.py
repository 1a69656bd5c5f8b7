"""Which of robosuite's observables an environment computes: all of them, or only those a policy reads
and those their sensors read in turn (robosuite computes every one at every control step; a policy
reads a few). A mixin of :class:`~vantage.sim.env.ViewpointEnv`, which gives it ``env`` (the robosuite
environment), ``task``, ``image_key`` and ``_kept_observations``.
"""

from __future__ import annotations

import collections
from collections.abc import Iterable
from typing import Any

from vantage.cameras import CAMERA_KEY
from vantage.errors import VantageError


class _CacheLog(dict):
    """robosuite's observation cache, recording for each observable's sensor whose results it looks up
    (``current``: the observable whose sensor runs now; an entry counts as its last writer's)."""

    def __init__(self) -> None:
        super().__init__()
        self.current = ""
        self.reads: dict[str, set[str]] = collections.defaultdict(set)
        self.writers: dict[str, str] = {}

    def __setitem__(self, key: str, value: Any) -> None:
        self.writers[key] = self.current
        super().__setitem__(key, value)

    def __contains__(self, key: object) -> bool:
        self._read(str(key))
        return super().__contains__(key)

    def __getitem__(self, key: str) -> Any:
        self._read(key)
        return super().__getitem__(key)

    def get(self, key: str, default: Any = None) -> Any:
        self._read(key)
        return super().get(key, default)

    def _read(self, key: str) -> None:
        self.reads[self.current].add(self.writers.get(key, key))


class KeptObservables:
    """The observations an environment gives, and switching off the ones nobody reads."""

    env: Any
    task: Any
    image_key: str
    _kept_observations: set[str] | None

    @property
    def observation_keys(self) -> tuple[str, ...]:
        """Every observation this environment can give: the camera image and pose, robosuite's observables,
        then robosuite's concatenation of each modality's (``robot0_proprio-state``, ``object-state``)."""
        return (self.image_key, CAMERA_KEY, *self.env._observables, *self._modality_keys())

    def _modality_keys(self) -> dict[str, list[str]]:
        """robosuite's concatenated observation of each modality, and the observables it is made of."""
        groups: dict[str, list[str]] = {}
        for name, observable in self.env._observables.items():
            groups.setdefault(f"{observable.modality}-state", []).append(name)
        return groups

    def keep_observations(self, keys: Iterable[str]) -> None:
        """Compute only the observations named in ``keys`` (and those their sensors read) from now on.

        robosuite computes every observable of a task at every control step (PickPlaceCan has 27,
        mostly poses of objects relative to the gripper) and updates each at every substep; a policy
        reads a few. The others are switched off, again after every reset (a pick-and-place reset
        re-enables its object's). A sensor may read another's result from robosuite's observation
        cache (e.g. ``robot0_joint_pos_cos`` reads ``robot0_joint_pos``): the sensors are run on a cache
        that records what each looks up (:meth:`_sensor_reads`), and those observables are kept too, so
        every kept observation has the numbers it has with all of them on. A modality's concatenation
        (``robot0_proprio-state``) keeps all of that modality's observables. A key the task does not
        have is refused in one line.
        """
        names = list(self.env._observables)
        groups = self._modality_keys()
        wanted = set(keys) - {self.image_key, CAMERA_KEY}  # drawn by this environment, not robosuite
        unknown = sorted(wanted - set(names) - set(groups))
        if unknown:
            raise VantageError(
                f"observation {unknown[0]!r} is not one of {self.task.name}'s: use one of {', '.join(names)}"
            )
        wanted = {part for key in wanted for part in groups.get(key, [key])}  # a modality: all of its own
        reads = self._sensor_reads()
        kept, frontier = set(), list(wanted)
        while frontier:
            name = frontier.pop()
            if name not in kept:
                kept.add(name)
                frontier.extend(reads[name] & reads.keys())
        self._kept_observations = kept
        self._apply_kept_observations()

    def _apply_kept_observations(self) -> None:
        """Switch off robosuite's observables that are not kept (a pick-and-place reset re-enables its
        object's). Only those: robosuite's ``set_enabled`` also zeroes an observable's value and timer."""
        if self._kept_observations is None:
            return
        for name, observable in self.env._observables.items():
            if name not in self._kept_observations and observable.is_enabled():
                observable.set_enabled(False)

    def _sensor_reads(self) -> dict[str, set[str]]:
        """For each robosuite observable, the observables whose results its sensor reads.

        The sensors run in robosuite's order on one cache, as its updates do, twice: the cache outlives
        an update, and a sensor may read an entry that a later one writes (PickPlaceCan's
        ``Can_to_robot0_eef_pos`` reads ``Can_pos``, which comes after it, and returns zeros until it is
        there). An entry a sensor wrote for another (that sensor writes the ``…_quat`` entry its sibling
        reads) counts as its writer's.
        """
        log = _CacheLog()
        for _ in range(2):
            for name, observable in self.env._observables.items():
                log.current = name
                log[name] = observable._sensor(log)
        return {name: log.reads[name] - {name} for name in self.env._observables}
