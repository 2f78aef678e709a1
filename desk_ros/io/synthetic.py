# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Seeded synthetic DESK recordings, written in every robot's native files.

A peg transfer is simulated as keyframes of both arms (three pegs, seven
surgemes each, failed attempts followed by retries, pauses between
surgemes), joined by minimum-jerk motion, then sampled at the robot's rate
and written in its units and file layout. Robots differ where it matters
for transfer: units, sampling rate, workspace scale and placement,
orientation behaviour, gripper encoding; subjects differ in speed, tremor,
pauses and failure rate. The joint angles written are smooth functions of
the pose, not inverse kinematics. Everything measured on these files is
synthetic and must be labelled so.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from desk_ros.core.frames import matrix_from_rpy, quaternion_from_matrix, rpy_from_matrix
from desk_ros.core.trial import ARMS
from desk_ros.core.vocabulary import DESK_SURGEMES
from desk_ros.io.errors import InputError
from desk_ros.io.readers import ANNOTATION_FILE, FORMATS, FRAME_TIMES_FILE
from desk_ros.io.readers.taurus_sim import METRES_PER_INCH

__all__ = [
    'BASE_SECONDS',
    'FAILURE_RETRY',
    'Keyframe',
    'PROFILES',
    'RobotProfile',
    'SYNTHETIC_MARK',
    'Subject',
    'VIDEO_FPS',
    'WRITERS',
    'generate',
    'generated_folder',
    'is_synthetic',
    'make_subjects',
    'write_trial',
]

BASE_SECONDS = {'S1': 3.0, 'S2': 2.5, 'S3': 1.5, 'S4': 4.0, 'S5': 2.5, 'S6': 3.0, 'S7': 3.0}
FAILURE_RETRY = {'S2': ('S2',), 'S3': ('S2', 'S3'), 'S5': ('S5',), 'S7': ('S7',)}
VIDEO_FPS = 15.0
SYNTHETIC_MARK = 'SYNTHETIC.md'


@dataclass(frozen=True)
class RobotProfile:
    """How one robot differs: rate, workspace, orientation and joints."""

    rate_hz: float
    centre: tuple[float, float, float]  # metres, robot frame
    scale: float  # metres between the two arms' peg areas
    rpy_left: tuple[float, float, float]
    rpy_right: tuple[float, float, float]
    joints: int


PROFILES = {
    'yumi': RobotProfile(8.5, (0.35, 0.0, 0.05), 0.10, (-2.2, 0.1, -3.0), (2.2, -0.2, 2.9), 7),
    'taurus': RobotProfile(
        250.0, (0.33, 0.0, 0.14), 0.05, (1.5, -1.2, 0.4), (-2.0, -1.1, -1.2), 0
    ),
    'taurus_sim': RobotProfile(
        30.0, (0.33, 0.0, 0.14), 0.05, (1.5, -1.2, 0.4), (-2.0, -1.1, -1.2), 7
    ),
    'dvrk': RobotProfile(100.0, (0.0, 0.0, -0.12), 0.04, (3.0, 0.0, 1.5), (3.0, 0.0, -1.5), 6),
}


@dataclass(frozen=True)
class Subject:
    """An operator's habits."""

    name: str
    speed: float  # duration multiplier
    tremor_m: float  # tremor amplitude, metres at unit scale
    pause_prob: float
    fail_prob: float


def make_subjects(count: int, rng: np.random.Generator) -> list[Subject]:
    """``count`` operators S1..Sn with random habits."""
    return [
        Subject(
            f'S{i + 1}',
            float(rng.uniform(0.7, 1.4)),
            float(rng.uniform(0.0005, 0.002)),
            float(rng.uniform(0.1, 0.5)),
            float(rng.uniform(0.03, 0.12)),
        )
        for i in range(count)
    ]


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


# (time, position, rpy, opening): where an arm is at a moment of its scripted motion
Keyframe = tuple[float, np.ndarray, np.ndarray, float]


class _Script:
    """Keyframes of both arms (time, position, rpy, opening) and the segments."""

    def __init__(self, profile: RobotProfile, rng: np.random.Generator, subject: Subject):
        self.profile, self.rng, self.subject = profile, rng, subject
        self.t = 0.0
        centre = np.asarray(profile.centre)
        self.home = {
            'left': centre + [0.0, 0.8 * profile.scale, 0.4 * profile.scale],
            'right': centre + [0.0, -0.8 * profile.scale, 0.4 * profile.scale],
        }
        self.base_rpy = {
            'left': np.asarray(profile.rpy_left),
            'right': np.asarray(profile.rpy_right),
        }
        self.keys = {
            arm: [(0.0, self.home[arm].copy(), self.base_rpy[arm].copy(), 1.0)] for arm in ARMS
        }
        self.segments: list[tuple[str, float, float, bool]] = []

    def pose(self, arm: str) -> Keyframe:
        return self.keys[arm][-1]

    def step(
        self,
        surgeme: str,
        moves: dict[str, tuple[np.ndarray, np.ndarray, float]],
        passed: bool = True,
    ) -> None:
        """Run one surgeme: ``moves`` maps arm to (position, rpy offset, opening)."""
        duration = BASE_SECONDS[surgeme] * self.subject.speed * float(self.rng.lognormal(0.0, 0.2))
        start, end = self.t, self.t + duration
        for arm in ARMS:
            _, pos, rpy, grip = self.pose(arm)
            target = moves.get(arm)
            if target is None:
                self.keys[arm].append((end, pos, rpy, grip))
                continue
            new_pos, rpy_offset, new_grip = target
            new_rpy = self.base_rpy[arm] + rpy_offset
            if new_grip != grip:  # the gripper moves in the last third, after the arm has arrived
                self.keys[arm].append((start + 0.65 * duration, new_pos, new_rpy, grip))
            self.keys[arm].append((end, new_pos, new_rpy, new_grip))
        self.segments.append((surgeme, start, end, passed))
        self.t = end
        if self.rng.random() < self.subject.pause_prob:
            self.t += float(self.rng.uniform(0.3, 1.5))
            for arm in ARMS:
                _, pos, rpy, grip = self.pose(arm)
                self.keys[arm].append((self.t, pos, rpy, grip))

    def jitter(self, scale: float = 0.08) -> np.ndarray:
        return self.rng.normal(0.0, scale * self.profile.scale, 3)


def _transfer_script(
    profile: RobotProfile, rng: np.random.Generator, *, subject: Subject, giver: str
) -> _Script:
    """Script three peg transfers handed from ``giver`` to the other arm, with failed retries."""
    script = _Script(profile, rng, subject)
    for _ in range(3):
        transfer = _Transfer.drawn(profile, rng, giver)
        for surgeme in DESK_SURGEMES:
            while surgeme in FAILURE_RETRY and rng.random() < subject.fail_prob:
                script.step(surgeme, transfer.targets(script, surgeme, False), False)
                for retry in FAILURE_RETRY[surgeme][:-1]:
                    script.step(retry, transfer.targets(script, retry, True), True)
            script.step(surgeme, transfer.targets(script, surgeme, True), True)
        receiver = transfer.receiver
        script.step('S1', {receiver: (script.home[receiver], ZERO3, 1.0)})
        script.segments.pop()  # the return home is not a surgeme
    return script


ZERO3 = np.zeros(3)
_SIDE = {'left': 1.0, 'right': -1.0}


@dataclass(frozen=True)
class _Transfer:
    """Where one peg transfer's arms go: the peg, the pole, the meeting point, the turns."""

    giver: str
    receiver: str
    scale: float
    peg: np.ndarray
    pole: np.ndarray
    meet: np.ndarray
    up: np.ndarray
    tilt: np.ndarray
    twist: np.ndarray

    @classmethod
    def drawn(cls, profile: RobotProfile, rng: np.random.Generator, giver: str) -> '_Transfer':
        """Draw a transfer's peg and pole places (two draws of ``rng``, in that order)."""
        receiver = 'right' if giver == 'left' else 'left'
        scale, centre = profile.scale, np.asarray(profile.centre)
        peg = centre + [rng.uniform(-0.3, 0.3) * scale, _SIDE[giver] * 0.6 * scale, 0.0]
        pole = centre + [rng.uniform(-0.3, 0.3) * scale, _SIDE[receiver] * 0.6 * scale, 0.0]
        return cls(
            giver,
            receiver,
            scale,
            peg,
            pole,
            meet=centre + [0.0, 0.0, 0.3 * scale],
            up=np.array([0.0, 0.0, 0.35 * scale]),
            tilt=np.array([0.0, 0.25, 0.0]),
            twist=np.array([0.0, 0.0, 0.45 * _SIDE[giver]]),
        )

    def targets(self, script: _Script, surgeme: str, passed: bool) -> dict[str, tuple]:
        """Return each moving arm's (position, rpy, opening) at the end of ``surgeme``."""
        giver, receiver, up, twist = self.giver, self.receiver, self.up, self.twist
        if surgeme == 'S1':
            return {giver: (self.peg + up + script.jitter(), ZERO3, 1.0)}
        if surgeme == 'S2':
            return {giver: (self.peg + script.jitter(0.02), self.tilt, 0.0 if passed else 1.0)}
        if surgeme == 'S3':
            return {giver: (self.peg + 1.3 * up, ZERO3, 1.0 if not passed else 0.0)}
        if surgeme == 'S4':
            return {
                giver: (self.meet + [0, _SIDE[giver] * 0.08 * self.scale, 0], twist, 0.0),
                receiver: (self.meet + [0, _SIDE[receiver] * 0.08 * self.scale, 0], -twist, 1.0),
            }
        if surgeme == 'S5':
            _, gpos, _, _ = script.pose(giver)
            _, rpos, _, _ = script.pose(receiver)
            return {
                giver: (
                    gpos + [0, _SIDE[giver] * 0.15 * self.scale, 0],
                    ZERO3,
                    1.0 if passed else 0.0,
                ),
                receiver: (rpos, -twist, 0.0 if passed else 1.0),
            }
        if surgeme == 'S6':
            return {
                receiver: (self.pole + up + script.jitter(), ZERO3, 0.0),
                giver: (script.home[giver], ZERO3, 1.0),
            }
        if surgeme == 'S7':
            return {receiver: (self.pole + script.jitter(0.02), self.tilt, 1.0 if passed else 0.0)}
        raise InputError(f'no transfer motion for surgeme {surgeme!r}')


def _sample(keys: list[Keyframe], times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions, rpy and openings at ``times`` along minimum-jerk keyframe motion."""
    key_t = np.array([k[0] for k in keys])
    values = np.array([np.concatenate([k[1], k[2], [k[3]]]) for k in keys])
    upper = np.clip(np.searchsorted(key_t, times, side='right'), 1, len(key_t) - 1)
    span = np.maximum(key_t[upper] - key_t[upper - 1], 1e-9)
    s = _min_jerk(np.clip((times - key_t[upper - 1]) / span, 0.0, 1.0))[:, None]
    out = values[upper - 1] + s * (values[upper] - values[upper - 1])
    return out[:, :3], out[:, 3:6], out[:, 6]


def _stamps(duration: float, rate: float, *, rng, offset: float) -> np.ndarray:
    steps = (1.0 / rate) * rng.uniform(0.85, 1.15, int(duration * rate * 1.2) + 10)
    stamps = offset + np.cumsum(steps)
    return stamps[stamps < duration]


def _fmt(values: np.ndarray, digits: int = 6) -> list[str]:
    return [f'{v:.{digits}f}' for v in values]


@dataclass(frozen=True)
class _ArmMotion:
    """One arm's simulated samples: stamps, positions (m), rotation matrices, openings, joints."""

    t: np.ndarray
    pos: np.ndarray
    rot: np.ndarray
    opening: np.ndarray
    joints: Optional[np.ndarray]


def _write_yumi(path: Path, motion: _ArmMotion) -> None:
    """Write the YuMi's text log: joints in degrees, a glued field, the gripper as a flag."""
    t, pos, rot, opening, joints = motion.t, motion.pos, motion.rot, motion.opening, motion.joints
    with open(path, 'w', encoding='utf-8') as out:
        for i in range(len(t)):
            r = rot[i].reshape(-1)
            glued = f'{pos[i, 2]:.8f}{r[0]:+.6f}'  # the real logger's missing comma
            fields = (
                [f'{t[i]:.2f}'] + _fmt(np.degrees(joints[i]), 2) + _fmt(pos[i, :2], 8) + [glued]
            )
            fields += _fmt(r[1:]) + ['True' if opening[i] < 0.5 else 'False']
            out.write(','.join(fields) + '\n')


def _write_taurus(path: Path, motion: _ArmMotion) -> None:
    """Write the Taurus II's table: rotation and positions in millionths, reversed angles."""
    t, pos, rot, opening = motion.t, motion.pos, motion.rot, motion.opening
    microns = pos * 1e6
    table = np.column_stack(
        [
            t,
            rot.reshape(-1, 9) * 1e6,
            microns,
            microns,
            rpy_from_matrix(rot)[:, ::-1] * 1e6,
            30.0 + 70.0 * opening,
        ]
    )
    np.savetxt(path, table, fmt=['%.6f'] + ['%.1f'] * 18 + ['%.4f'], delimiter=' ')


def _write_taurus_sim(path: Path, motion: _ArmMotion) -> None:
    """Write the simulated Taurus's table: inches, angles, joints, the gripper in degrees."""
    table = np.column_stack(
        [
            motion.t,
            motion.pos / METRES_PER_INCH,
            rpy_from_matrix(motion.rot),
            motion.joints,
            30.0 + 70.0 * motion.opening,
        ]
    )
    np.savetxt(path, table, fmt=['%.6f'] * 14 + ['%.4f'], delimiter=' ')


def _write_dvrk(path: Path, motion: _ArmMotion) -> None:
    """Write the dVRK's comma table: joints, quaternion, position, jaw."""
    table = np.column_stack(
        [motion.t, motion.joints, quaternion_from_matrix(motion.rot), motion.pos, motion.opening]
    )
    np.savetxt(path, table, fmt='%.6f', delimiter=', ')


WRITERS = {
    'yumi': _write_yumi,
    'taurus': _write_taurus,
    'taurus_sim': _write_taurus_sim,
    'dvrk': _write_dvrk,
}


def write_trial(
    folder: Path,
    robot: str,
    *,
    subject: Subject,
    trial: str,
    rng: np.random.Generator,
    start_time: float,
) -> list[Path]:
    """Simulate and write one trial of ``robot``; returns the paths written."""
    profile = PROFILES[robot]
    fmt = FORMATS[robot]
    folder = Path(folder) / subject.name
    folder.mkdir(parents=True, exist_ok=True)
    giver = 'left' if rng.random() < 0.5 else 'right'
    script = _transfer_script(profile, rng, subject=subject, giver=giver)
    duration = script.t + 1.0
    written = []
    for index, arm in enumerate(ARMS):
        t = _stamps(duration, profile.rate_hz, rng=rng, offset=0.05 * index)
        pos, rpy, opening = _sample(script.keys[arm], t)
        tremor = subject.tremor_m * profile.scale / 0.1
        pos = (
            pos
            + tremor * np.sin(2 * np.pi * 8.0 * t + rng.uniform(0, 6))[:, None]
            + rng.normal(0.0, 0.2 * tremor, pos.shape)
        )
        rpy = rpy + rng.normal(0.0, 0.005, rpy.shape)
        if robot == 'yumi':
            opening = (opening > 0.5).astype(float)
            idle = int(rng.integers(2, 6))  # the YuMi log repeats its first line while idle
            t = np.concatenate([np.full(idle, t[0]), t])
            pos, rpy, opening = (
                np.concatenate([np.repeat(a[:1], idle, axis=0), a]) for a in (pos, rpy, opening)
            )
        joints = (
            np.column_stack(
                [np.sin(rpy[:, k % 3] + pos[:, k % 3] * (k + 1)) for k in range(profile.joints)]
            )
            if profile.joints
            else None
        )
        path = fmt.arm_path(folder, subject=subject.name, trial=trial, arm=arm)
        WRITERS[robot](
            path, _ArmMotion(start_time + t, pos, matrix_from_rpy(rpy), opening, joints)
        )
        written.append(path)
    frames = start_time + np.arange(0.0, duration, 1.0 / VIDEO_FPS) + rng.uniform(0.0, 0.02)
    ts_path = folder / FRAME_TIMES_FILE.format(subject=subject.name, trial=trial)
    ts_path.write_text(''.join(f'{f:.3f}\n' for f in frames), encoding='utf-8')
    annot_path = folder / ANNOTATION_FILE.format(subject=subject.name, trial=trial)
    with open(annot_path, 'w', encoding='utf-8') as out:
        for surgeme, start, end, passed in script.segments:
            first = int(np.searchsorted(frames, start_time + start)) + 1
            last = max(first, int(np.searchsorted(frames, start_time + end, side='right')))
            out.write(f'{first} {min(last, len(frames))} {surgeme} {passed}\n')
    return written + [ts_path, annot_path]


def generate(
    folder: Path, robot: str, *, subjects: int = 4, trials: int = 3, seed: int = 0
) -> list[Path]:
    """Write ``subjects`` x ``trials`` synthetic trials of ``robot`` under ``folder``."""
    if robot not in PROFILES:
        raise InputError(f'unknown robot {robot!r}; known: {", ".join(PROFILES)}')
    rng = np.random.default_rng([seed, sorted(PROFILES).index(robot)])
    paths = []
    clock = 1.6e9
    for subject in make_subjects(subjects, rng):
        for k in range(trials):
            paths += write_trial(
                folder, robot, subject=subject, trial=f'T{k + 1}', rng=rng, start_time=clock
            )
            clock += 600.0
    mark = Path(folder) / SYNTHETIC_MARK
    mark.write_text(
        f'Synthetic DESK recordings written by desk_ros.io.synthetic: robot {robot}, '
        f'{subjects} subjects x {trials} trials, seed {seed}. Not real data.\n',
        encoding='utf-8',
    )
    return paths + [mark]


def generated_folder(folder: Path, robot: str, *, subjects: int, trials: int, seed: int) -> Path:
    """Return ``folder``, first writing a seeded synthetic recording set there if there is none."""
    if not is_synthetic(folder):
        generate(folder, robot, subjects=subjects, trials=trials, seed=seed)
    return folder


def is_synthetic(folder: Path) -> bool:
    """Whether ``folder`` (or a parent) was written by this generator."""
    folder = Path(folder).resolve()
    return any((p / SYNTHETIC_MARK).exists() for p in [folder, *folder.parents])
