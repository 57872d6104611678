"""Experiment configuration: frozen pydantic models, read from YAML, overridden with ``--set``.

The flow is the one of fastapi-cli's config: read the YAML file -> apply ``--set key.path=value``
overrides to the raw mapping -> validate once with :meth:`ExperimentConfig.model_validate`.
Every number carries its unit in the field description. Defaults are the paper's values as
settled by SPEC.md (section numbers in the descriptions point into SPEC).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

from cnnav.errors import ConfigError, Invalid, located, validate_model
from cnnav.userfiles import read_text

DEFAULT_CONFIG = Path("configs/default.yaml")

#: libyaml's parser and emitter where PyYAML was built with it (the usual wheels), else the
#: Python ones: the same resolver and constructors, so the same values and text (tested), at
#: 0.6 instead of 4.7 ms to read a config file and 1.2 instead of 4.4 ms to write one (every
#: process reads a config and an arena; a compare task, its configs)
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


#: what a YAML document may hold once its aliases are expanded: a config has ~300 values, an
#: arena with hundreds of walls a few thousand. A "billion laughs" document (aliases of
#: aliases) is a few hundred bytes that expand to 10^9 values: refused before it expands
MAX_YAML_VALUES = 100_000
#: how deep a YAML document may nest (a config nests 4 levels; JSON's encoder and Python's
#: YAML constructor recurse, and fail near 1,000)
MAX_YAML_DEPTH = 32


class YamlRefused(ValueError):
    """A document YAML can read but cnnav refuses (an alias bomb, a key given twice, too
    deep): ``key`` (dotted path, or ``line N``) and ``message`` for the error line."""

    def __init__(self, key: str | None, message: str):
        super().__init__(f"{key}: {message}" if key else message)
        self.key, self.message = key, message

    def within(self, parent: str) -> str:
        """The key path of a value given at ``parent`` (``--set rdcnn={...}``)."""
        if not self.key:
            return parent
        return parent + self.key if self.key.startswith("[") else f"{parent}.{self.key}"


def yaml_load(text: str) -> Any:
    """``yaml.safe_load``, on libyaml where present, refusing (:class:`YamlRefused`) what
    :func:`check_yaml_nodes` refuses before anything is built. A document libyaml refuses is
    parsed again in Python, whose error is raised (the same line and column; its message
    names the offending character or token, which libyaml's often does not)."""
    try:
        return _load(text, _LOADER)
    except yaml.YAMLError as exc:
        if _LOADER is yaml.SafeLoader:
            raise
        try:
            return _load(text, yaml.SafeLoader)
        except RecursionError:  # Python's parser recurses where libyaml stopped in time
            raise exc from None


def _load(text: str, loader_cls) -> Any:
    loader = loader_cls(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        check_yaml_nodes(node)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def check_yaml_nodes(root) -> None:
    """Refuse a composed YAML document (its node graph, aliases not yet expanded) that
    expands to more than :data:`MAX_YAML_VALUES` values, nests deeper than
    :data:`MAX_YAML_DEPTH`, holds an alias of a node inside itself, or gives a key twice in
    one mapping (YAML would keep the last one silently). Each node is visited once, so
    this costs what the document's text does, not what it expands to (~0.1 ms a config)."""
    _NodeCheck().size(root, 1)


class _NodeCheck:
    """:func:`check_yaml_nodes`' walk: each collection's expanded size, once (an alias is
    the node it names: the same object), and the key path down to the node at hand."""

    def __init__(self):
        self.sizes: dict[int, int] = {}
        self.open: set[int] = set()  # the collections being walked: an alias to one is a loop
        self.path: list[str | int] = []  # keys and list indices

    def where(self) -> str | None:
        out = ""
        for part in self.path:
            out += f"[{part}]" if isinstance(part, int) else f".{part}" if out else part
        return out or None

    def size(self, node, depth: int) -> int:
        if type(node) is yaml.ScalarNode:  # most nodes: no alias of a scalar expands
            return 1
        key = id(node)
        if key in self.sizes:
            return self.sizes[key]
        if key in self.open:
            raise YamlRefused(self.where(), "an alias refers to the node that holds it")
        if depth > MAX_YAML_DEPTH:
            raise YamlRefused(self.where(), f"nested deeper than {MAX_YAML_DEPTH} levels")
        self.open.add(key)
        total, path = 1, self.path
        if isinstance(node, yaml.MappingNode):
            seen: dict[tuple[str, str], int] = {}  # (tag, text) of a key -> its line
            for k, v in node.value:
                scalar = type(k) is yaml.ScalarNode
                name = str(k.value) if scalar else "?"
                if scalar and k.tag != "tag:yaml.org,2002:merge":  # a merge key may repeat
                    line, first = k.start_mark.line + 1, seen.get((k.tag, k.value))
                    if first is not None:
                        path.append(name)
                        lines = f"line {line}" if first == line else f"lines {first} and {line}"
                        raise YamlRefused(self.where(), f"the key is given twice ({lines}); "
                                          "YAML would keep only the last")
                    seen[(k.tag, k.value)] = line
                path.append(name)
                total += self.size(k, depth + 1) + self.size(v, depth + 1)
                path.pop()
        else:
            for i, v in enumerate(node.value):
                path.append(i)
                total += self.size(v, depth + 1)
                path.pop()
        self.open.discard(key)
        if total > MAX_YAML_VALUES:
            raise YamlRefused(None, f"its aliases expand to more than {MAX_YAML_VALUES:,} "
                              "values (an alias bomb?); write the values out")
        self.sizes[key] = total
        return total


def yaml_dump(data: Any) -> str:
    """``yaml.safe_dump(data, sort_keys=False)``, on libyaml where present."""
    return yaml.dump(data, Dumper=_DUMPER, sort_keys=False)


class Frozen(BaseModel):
    """Base of every config section (and of arena files): immutable, unknown keys rejected,
    every number finite (``.inf`` and ``.nan`` are rejected where they are read, not met
    later as an OverflowError or a run that "succeeds" with NaN poses)."""

    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True,
                              allow_inf_nan=False)


#: bounds on the work a config may ask for: a settle that never settles runs t_max / dt
#: steps (the defaults: 2,000), every action of a run settles once
MAX_SETTLE_STEPS = 1_000_000
#: actions of a learning run (default 15,000) and of a test episode (default 2,000)
MAX_LEARN_ACTIONS = 10_000_000
MAX_TEST_ACTIONS = 1_000_000


# --------------------------------------------------------------------------- RD-CNN (SPEC §4)
class RDCNNConfig(Frozen):
    """Two-layer 4x4 reaction-diffusion CNN (Eq. 1) and how it is integrated until it settles."""

    mu: float = Field(-0.7, description="mu of Eq. 1 [dimensionless]")
    eps: float = Field(1.1, description="epsilon of Eq. 1 [dimensionless]")
    s: float = Field(0.9, description="cross-layer coupling s of Eq. 1 [dimensionless]")
    d1: float = Field(0.05, ge=0, description="diffusion of layer 1, D1 [1/time unit]")
    d2: float = Field(15.0, ge=0, description="diffusion of layer 2, D2 [1/time unit]")
    integrator: Literal["etd2", "euler"] = Field(
        "etd2",
        description="'etd2': second-order exponential time differencing (ETD2RK) with the "
        "linear-region dynamics integrated exactly per DCT mode; 'euler': forward Euler "
        "(needs dt <= 0.01)",
    )
    dt: float = Field(0.2, gt=0, le=1.0, description="integration step [time units of Eq. 1]")
    t_max: float = Field(
        400.0, gt=0, description="give up after this time; the pattern is sign(x1) [time units]"
    )
    deriv_tol: float = Field(
        1e-2, gt=0, description="settled when max |dx/dt| < deriv_tol and every |x1| > 1 [1/time]"
    )
    check_every: int = Field(
        2, ge=1, le=1000, description="test the settle condition every this many steps [steps]"
    )
    x2_init: float = Field(
        0.005, ge=0, description="x2 starts ~ U(-x2_init, x2_init), fresh every settle [state]"
    )

    @model_validator(mode="after")
    def _stable_step(self) -> RDCNNConfig:
        if self.integrator == "euler" and self.dt > 0.01:
            raise ValueError("dt: forward Euler diverges for dt > 0.01 (stiffest eigenvalue ~ -104)")
        if self.t_max / self.dt > MAX_SETTLE_STEPS:
            raise ValueError(f"t_max / dt: {self.t_max / self.dt:.3g} integration steps a "
                             f"settle; at most {MAX_SETTLE_STEPS:,} (raise dt or lower t_max)")
        return self


# --------------------------------------------------------------------------- sensing neurons (SPEC §3)
class SensingConfig(Frozen):
    """Sensing neurons: SN(u) = u + theta_i(u), ten equal bins on [-1, 1]."""

    bins: int = Field(10, ge=1, le=1000, description="steps of each SN [count]")
    theta_min: float = Field(-3.0, description="lowest step amplitude [state]")
    theta_max: float = Field(3.0, description="highest step amplitude [state]")
    m0: float = Field(0.5, ge=0, description="initial half-width of the afferent noise [state]")
    aging: float = Field(
        0.999, gt=0, le=1, description="m <- aging * m after every action [dimensionless]"
    )
    inputs: Literal["six", "two_obstacle"] = Field(
        "six",
        description="which SNs feed the RD-CNN: 'six' (F, L, R, T, O, P, SPEC §4) or "
        "'two_obstacle' (paper §2.3.2, Fig. 3(b): only the L and R obstacle distances, into "
        "C(1,4) and C(4,1), every other first-layer cell 0; afferent learning on those two "
        "SNs only)",
    )
    afferent: Literal["negative", "below_baseline"] = Field(
        "negative",
        description="when the SNs are perturbed (§2.3.4): after an action with DRF < 0 "
        "('negative', the paper's rule), or with DRF below the pattern's running average "
        "increase b_q ('below_baseline': the paper's 'can be improved by including the "
        "dependence on the Reward function fluctuations')",
    )
    monotone: bool = Field(
        False,
        description="keep every SN an increasing function (§2.3.4: 'an increasing function "
        "constituted by ten variable amplitude steps'): a step change is kept only if theta "
        "stays non-decreasing over the bins",
    )

    @model_validator(mode="after")
    def _range(self) -> SensingConfig:
        if not self.theta_min <= 0 <= self.theta_max:
            raise ValueError("theta_min <= 0 <= theta_max is required (untrained SN is identity)")
        return self


# --------------------------------------------------------------------------- selection / motor map (SPEC §5)
class LearningConfig(Frozen):
    """Selection network (pattern vector) and motor-map learning, with the stop rules."""

    sigma0: float = Field(
        0.3, gt=0, description="initial exploration std of a pattern [weight] (docs/reproduction.md)"
    )
    lam: float = Field(0.99, gt=0, le=1, description="sigma <- lam * sigma at every use [dimensionless]")
    eps: float = Field(0.1, gt=0, description="motor-map learning rate epsilon (Eq. 5) [dimensionless]")
    beta: float = Field(0.1, gt=0, le=1, description="rate of the DRF baseline b_q [dimensionless]")
    stop_sigma: float = Field(1e-4, ge=0, description="stop when mean sigma over the window drops below [weight]")
    stop_window: int = Field(1000, ge=1, le=MAX_TEST_ACTIONS,
                             description="window of the sigma stop rule [actions]")
    stop_targets: int = Field(5000, ge=1, description="stop after this many targets found [count]")
    max_actions: int = Field(15000, ge=1, le=MAX_LEARN_ACTIONS,
                             description="stop after this many actions [count]")
    weights: Literal["clip", "simplex"] = Field(
        "clip",
        description="after Eq. 5: clip each k to [0, 1] (SPEC §5), or project k onto the simplex "
        "{k >= 0, sum k = weight_sum} (the constraint of §2.3.3 kept through learning)",
    )
    weight_sum: float = Field(
        1.0, gt=0, le=3, description="sum of k on the simplex (weights: simplex) [dimensionless]"
    )
    targets: Literal["places", "random"] = Field(
        "places",
        description="learning targets: a random order over the arena's targets (SPEC §8), or "
        "each new one at a random free point of the arena (§4.1-4.2: 'six targets randomly "
        "placed', 'another target appears in the arena')",
    )
    target_clearance_m: float = Field(
        0.4, ge=0, le=2, description="random targets: least distance to a wall or obstacle [m]"
    )
    signal: Literal["drf", "task"] = Field(
        "drf",
        description="what the motor map learns from (Eq. 5 and the baseline b_q, and the "
        "afferent rule's 'unsuccessful'): 'drf', DRF = RF(t) - RF(t-1) (the paper), or 'task', "
        "the per-step task reward of reward.task (docs/baselines.md: the learned-task policy)",
    )
    phase_deg: float = Field(
        0.0, ge=0, le=90,
        description="per-pattern action phase (§4.1: 'the phase of the actions associated "
        "with each pattern is randomly initialized within the range [-20°, 20°]'): a rotation "
        "offset phi_q ~ U(-phase_deg, phase_deg) at a pattern's first occurrence, added to A_F "
        "and learned by the motor map as k is (its noise sigma_q * phase_deg); 0: none [deg]",
    )


# --------------------------------------------------------------------------- reward (SPEC §7)
class TaskRewardConfig(Frozen):
    """The task reward (cnnav's, not the paper's: :func:`cnnav.model.reward.task_reward`,
    docs/baselines.md), per action: ``target_bonus`` per target found, plus
    ``progress_per_m`` times the decrease of the geodesic distance to the target active at
    the action's start, minus ``contact_penalty`` per contact event, minus ``step_cost``."""

    target_bonus: float = Field(10.0, ge=0, description="per target found [reward]")
    progress_per_m: float = Field(1.0, ge=0, description="per metre of geodesic distance to "
                                  "the active target won (lost: negative) [reward/m]")
    contact_penalty: float = Field(1.0, ge=0, description="per contact event (an action in "
                                   "which a contact began) [reward]")
    step_cost: float = Field(0.01, ge=0, description="per action [reward]")


class RewardConfig(Frozen):
    """RF = h_o RF_o + h_a RF_a + h_p RF_p (Eq. 2-3), and the task reward."""

    h_o: float = Field(1.0, ge=0, description="weight of the optomotor term [dimensionless]")
    h_a: float = Field(10.0, ge=0, description="weight of the avoidance term [dimensionless]")
    h_p: float = Field(10.0, ge=0, description="weight of the phonotaxis term [dimensionless]")
    obstacle_gain: float = Field(
        8.0, gt=0, description="r_i = -exp(-gain (d_i + 1)) on scaled distances [dimensionless]"
    )
    task: TaskRewardConfig = Field(
        TaskRewardConfig(), description="the task reward of the deep-RL baselines and of "
        "learning.signal: task")


# --------------------------------------------------------------------------- behaviours (SPEC §6)
class Weights(Frozen):
    """Behaviour weights (k_o, k_a, k_p)."""

    k_o: float = Field(ge=0, description="optomotor weight [dimensionless]")
    k_a: float = Field(ge=0, description="obstacle-avoidance weight [dimensionless]")
    k_p: float = Field(ge=0, description="phonotaxis weight [dimensionless]")


class BumperReflexConfig(Frozen):
    """The bumper reflex of obstacle avoidance (paper §3: "for the obstacle avoidance behavior
    both contact sensors (i.e. front and rear bumpers) and distance sensors were considered";
    :func:`cnnav.model.behaviours.bumper_escape`): after an action that pressed the front
    bumper, the next action backs off and turns on the spot away from the pressed side,
    whatever the pattern's weights (a pre-wired reflex, the same for every policy;
    docs/reproduction.md)."""

    enabled: bool = Field(True, description="use the bumper reflex (false: the sonars only, "
                          "as before it existed)")
    reverse_m: float = Field(0.1, ge=0, le=1, description="the escape backs off this far "
                             "first [m]")
    turn_deg: float = Field(45.0, gt=0, le=180, description="then turns this far away from "
                            "the pressed side [deg]")
    blocked_frac: float = Field(0.2, gt=0, le=1, description="only after an action whose "
                                "forward move fell short of this share of the one commanded "
                                "(the bump stopped the robot; 1: after every front bump) "
                                "[dimensionless]")


class BehaviourConfig(Frozen):
    """Basic behaviours and the final action."""

    max_turn_deg: float = Field(90.0, gt=0, le=180, description="|A_F| is clipped to this [deg]")
    forward_m: float = Field(0.25, gt=0, le=2, description="forward move of every action [m]")
    avoid_gain: float = Field(0.25, gt=0, description="w = gain (1/D^2 - 1/D_max^2) [m^2]")
    side_bearing_deg: float = Field(40.0, gt=0, lt=90, description="bearing of the L/R pairs [deg]")
    fixed: Weights = Field(
        Weights(k_o=0.05, k_a=0.35, k_p=0.2),
        description="weights of the 'fixed' policy (paper §4.3)",
    )
    bumper: BumperReflexConfig = BumperReflexConfig()


# --------------------------------------------------------------------------- robot and sensors (SPEC §8)
class SonarSpec(Frozen):
    """One sonar transducer of the front ring."""

    x_mm: float = Field(description="position forward of the rotation centre [mm]")
    y_mm: float = Field(description="position to the left of the rotation centre [mm]")
    heading_deg: float = Field(ge=-180, le=180, description="beam axis, CCW from forward [deg]")


P3AT_SONARS = (
    SonarSpec(x_mm=147, y_mm=136, heading_deg=90),
    SonarSpec(x_mm=193, y_mm=119, heading_deg=50),
    SonarSpec(x_mm=227, y_mm=79, heading_deg=30),
    SonarSpec(x_mm=245, y_mm=27, heading_deg=10),
    SonarSpec(x_mm=245, y_mm=-27, heading_deg=-10),
    SonarSpec(x_mm=227, y_mm=-79, heading_deg=-30),
    SonarSpec(x_mm=193, y_mm=-119, heading_deg=-50),
    SonarSpec(x_mm=147, y_mm=-136, heading_deg=-90),
)

P3AT_BODY = (
    (0.313, 0.18),
    (0.18, 0.2525),
    (-0.18, 0.2525),
    (-0.313, 0.18),
    (-0.313, -0.18),
    (-0.18, -0.2525),
    (0.18, -0.2525),
    (0.313, -0.18),
)


class SonarConfig(Frozen):
    """The sonar ring and its grouping into the L / F / R pairs."""

    ring: tuple[SonarSpec, ...] = Field(P3AT_SONARS, min_length=1, description="sonar geometry")
    left: tuple[int, int] = Field((1, 2), description="sonar numbers of the left pair")
    front: tuple[int, int] = Field((3, 4), description="sonar numbers of the front pair")
    right: tuple[int, int] = Field((5, 6), description="sonar numbers of the right pair")
    min_m: float = Field(0.15, ge=0, description="shortest range [m]")
    max_m: float = Field(5.0, gt=0, description="longest range; saturates here [m]")
    beam_deg: float = Field(30.0, ge=0, le=90, description="full beam width [deg]")
    rays: int = Field(5, ge=1, le=64, description="rays across the beam, nearest hit wins [count]")
    noise_m: float = Field(
        0.03,
        ge=0,
        description="std of Gaussian range noise on echoes [m]; the paper's simulator "
        "(MobileSim) has noisy sonars, and without noise the world is deterministic and the "
        "fixed and random policies get caught in limit cycles",
    )

    @model_validator(mode="after")
    def _pairs(self) -> SonarConfig:
        n = len(self.ring)
        for name in ("left", "front", "right"):
            for i in getattr(self, name):
                if not 0 <= i < n:
                    raise ValueError(f"{name}: sonar {i} does not exist (ring has {n})")
        if self.min_m >= self.max_m:
            raise ValueError("min_m must be below max_m")
        return self


class TargetSensorConfig(Frozen):
    """Target (sound) sensor, §4.1."""

    range_m: float = Field(3.0, gt=0, description="detection range [m]")
    cone_deg: float = Field(90.0, gt=0, le=180, description="detects within +-cone of the heading [deg]")
    occluded: bool = Field(False, description="walls block the target sensor")


class BumperGeometry(Frozen):
    """Where the bumpers are on the body (:mod:`cnnav.robot.bumpers`)."""

    front_x_m: float = Field(0.18, description="contacts ahead of this press the front bumper "
                             "(the front face and diagonals of the P3-AT octagon) [m]")
    rear_x_m: float = Field(-0.18, description="contacts behind this press the rear bumper [m]")
    half_width_m: float = Field(0.2525, gt=0, description="each bumper spans the robot's width, "
                                "2 half_width_m, cut into the segments [m]")
    segments: int = Field(5, ge=1, le=7, description="segments of each bumper (a P3-AT's: 5; "
                          "the SIP has room for 7) [count]")
    press_cos: float = Field(0.5, ge=0, le=1, description="a contact presses a bumper only if "
                             "its normal's component along the robot's axis is at least this "
                             "(pushed in, not a corner sliding along a wall) [dimensionless]")

    @model_validator(mode="after")
    def _order(self) -> BumperGeometry:
        if self.rear_x_m >= self.front_x_m:
            raise ValueError("rear_x_m must be behind front_x_m")
        return self


class RobotConfig(Frozen):
    """The robot's body and sensors (Pioneer P3-AT)."""

    body: tuple[tuple[float, float], ...] = Field(
        P3AT_BODY, min_length=3, description="body polygon about the rotation centre [m]"
    )
    sonar: SonarConfig = SonarConfig()
    target: TargetSensorConfig = TargetSensorConfig()
    bumpers: BumperGeometry = BumperGeometry()


class SimConfig(Frozen):
    """The pymunk simulator: how one action is driven physically."""

    substep_s: float = Field(
        0.04,
        gt=0,
        le=0.1,
        description="fixed physics step [s]; the robot advances speed_m_s * substep_s per step, "
        "keep that well below half the thinnest wall",
    )
    speed_m_s: float = Field(0.5, gt=0, description="forward speed while driving [m/s]")
    turn_deg_s: float = Field(180.0, gt=0, description="rotation speed while turning [deg/s]")
    max_substeps: int = Field(
        400, ge=1, le=100_000,
        description="a rotation or a forward move gives up after this many steps [count]"
    )
    mass_kg: float = Field(12.0, gt=0, description="robot mass (P3-AT ~12 kg) [kg]")
    drive_force_n: float = Field(
        2000.0, gt=0, description="max force of the linear drive (PivotJoint max_force) [N]"
    )
    drive_torque_nm: float = Field(
        500.0, gt=0, description="max torque of the angular drive (GearJoint max_force) [N m]"
    )
    friction: float = Field(0.5, ge=0, description="Coulomb friction robot-wall [dimensionless]")
    iterations: int = Field(10, ge=1, le=100, description="pymunk solver iterations per step [count]")
    collision_slop_m: float = Field(
        0.002, ge=0, le=0.05, description="overlap pymunk tolerates between shapes [m]"
    )
    collision_bias: float = Field(
        1e-9,
        gt=0,
        lt=1,
        description="fraction of an overlap left uncorrected after 1 s (pymunk collision_bias) "
        "[dimensionless]",
    )
    heading_tol_deg: float = Field(
        0.05, gt=0, le=5, description="a rotation is done within this of its goal [deg]"
    )
    distance_tol_m: float = Field(
        0.0005, gt=0, le=0.05, description="a forward move is done within this of its goal [m]"
    )
    stall_m: float = Field(
        0.001,
        ge=0,
        description="a forward move stalls when it advances less than this per step [m/step]",
    )
    stall_deg: float = Field(
        0.05, ge=0, description="a rotation stalls when it turns less than this per step [deg/step]"
    )
    stall_substeps: int = Field(
        3, ge=1, description="... for this many consecutive steps (blocked by a wall) [count]"
    )
    settle_m: float = Field(
        0.004,
        gt=0,
        description="after an action, steps at rest until the body overlaps walls by less [m]",
    )
    settle_substeps: int = Field(
        10, ge=0, le=100_000, description="at most this many settling steps per action [count]"
    )


# --------------------------------------------------------------------------- phases
PAPER_SEQUENCES = {
    "P0": (1, 2, 3, 4, 5, 6),
    "P1": (2, 4, 6, 1, 3, 5),
    "P2": (1, 3, 5, 2, 4, 6),
    "P3": (3, 5, 2, 4, 6, 1),
}


class TestPhaseConfig(Frozen):
    """Test phase (§4.3): target sequences and the action cap."""

    __test__ = False  # not a pytest class

    sequences: dict[str, Annotated[tuple[int, ...], Field(min_length=1, max_length=1000)]] = Field(
        PAPER_SEQUENCES, min_length=1, max_length=100,
        description="named target sequences (Table 2): at least one, each of one target or more"
    )
    max_actions: int = Field(
        2000, ge=1, le=MAX_TEST_ACTIONS,
        description="a run that has not found every target by then is unfinished [count]"
    )
    second_arena: str = Field(
        "second_arena",
        description="arena of the Table 4 statistics (its own target sequence): a bundled "
        "arena's name or a file (relative to the config file)",
    )
    third_arena: str | None = Field(
        "third_arena",
        description="arena of Table 5 (generalisation beyond Table 4: Table 4's protocol, "
        "headings and caps, in an arena no parameter was chosen on): a bundled arena's name "
        "or a file (relative to the config file); null: no Table 5",
    )
    headings_deg: tuple[float, ...] = Field(
        tuple(float(h) for h in range(0, 360, 36)),
        min_length=1,
        max_length=360,
        description="initial headings of the Table 4 (and Table 5) runs [deg]",
    )
    moving_arena: str = Field(
        "moving_target",
        description="arena of the moving-target scenario (Fig. 10): a bundled arena's name or "
        "a file (relative to the config file)",
    )
    moving_max_actions: int = Field(
        400, ge=1, le=MAX_TEST_ACTIONS,
        description="the moving-target run gives up after this many actions [count]"
    )


class CeilingConfig(Frozen):
    """The ceiling (:mod:`cnnav.model.ceiling`, ``cnnav ceiling``): a table of weights per
    context of the stimuli, found by CMA-ES on the validation seeds, and the table that
    ``cnnav compare`` tests beside the paper's policies."""

    table: str | None = Field(
        "three_rooms",
        description="the ceiling table compare tests: a bundled table's name (cnnav/ceilings/, "
        "searched in that arena), a ceiling file (relative to the config file), or null: no "
        "ceiling column",
    )
    front_m: tuple[float, ...] = Field((0.6, 1.2), description="front range bin edges of the "
                                       "contexts [m]")
    phase_deg: tuple[float, ...] = Field((30.0,), description="|target phase| bin edges of the "
                                         "contexts [deg]")
    seed: int = Field(100, ge=0, description="first seed of the search (validation seeds: "
                      "nothing reported is searched on)")
    search_seeds: int = Field(3, ge=1, le=50, description="seeds each candidate is scored on "
                              "[count]")
    select_seeds: int = Field(10, ge=1, le=100, description="seeds the final candidates are "
                              "scored on to pick the table [count]")
    generations: int = Field(30, ge=1, le=1000, description="CMA-ES generations [count]")
    popsize: int = Field(14, ge=4, le=200, description="CMA-ES candidates per generation "
                         "[count]")
    sigma0: float = Field(0.25, gt=0, le=1, description="CMA-ES initial step size [weight]")
    max_actions: int = Field(1000, ge=1, description="the search's episodes give up after this "
                             "many actions (the final selection's after test.max_actions) "
                             "[count]")

    @model_validator(mode="after")
    def _edges(self) -> CeilingConfig:
        for name in ("front_m", "phase_deg"):
            v = getattr(self, name)
            if any(b <= a for a, b in zip(v, v[1:], strict=False)) or any(e < 0 for e in v):
                raise ValueError(f"{name}: bin edges must be >= 0 and increasing")
        return self


# --------------------------------------------------------------------------- P3-AT link (SPEC §9)
class PPOConfig(Frozen):
    """PPO's hyperparameters (Stable-Baselines3's defaults; the rest of SB3's are its
    defaults too, and every one is written into the run's summary)."""

    n_steps: int = Field(2048, ge=2, description="actions per rollout [count]")
    batch_size: int = Field(64, ge=2, description="minibatch size [count]")
    n_epochs: int = Field(10, ge=1, description="epochs per rollout [count]")
    learning_rate: float = Field(3e-4, gt=0, description="Adam step size [dimensionless]")
    gamma: float = Field(0.99, gt=0, le=1, description="discount per action [dimensionless]")


class SACConfig(Frozen):
    """SAC's hyperparameters (Stable-Baselines3's defaults, but ``train_freq``, 4 instead of
    1: docs/baselines.md; the rest of SB3's are its defaults too, and every
    one is written into the run's summary)."""

    learning_rate: float = Field(3e-4, gt=0, description="Adam step size of every network "
                                 "[dimensionless]")
    buffer_size: int = Field(1_000_000, ge=1, description="replay buffer [transitions]")
    learning_starts: int = Field(100, ge=0, description="actions before the first gradient "
                                 "step [count]")
    batch_size: int = Field(256, ge=1, description="minibatch size [count]")
    tau: float = Field(0.005, gt=0, le=1, description="soft (Polyak) update of the target "
                       "networks [dimensionless]")
    gamma: float = Field(0.99, gt=0, le=1, description="discount per action [dimensionless]")
    train_freq: int = Field(4, ge=1, description="a training round every this many actions "
                            "[count] (SB3's default: 1; 4 measured: docs/baselines.md)")
    gradient_steps: int = Field(1, ge=1, description="gradient steps per training round "
                                "[count] (SB3's default: 1)")


class BaselineConfig(Frozen):
    """The deep-RL baselines (``cnnav baseline train sac|ppo``, ``cnnav compare --baselines
    sac,ppo``): SAC and PPO of Stable-Baselines3 on the Gymnasium environment
    (:mod:`cnnav.rl.env`) in the learning arena, on the learning phase's targets
    (docs/baselines.md)."""

    steps: int | None = Field(
        None, ge=1, description="training budget [actions]; null: learning.max_actions, the "
        "motor map's budget")
    reward: Literal["task", "drf", "rf"] = Field(
        "task", description="the environment's reward: the task reward (reward.task), DRF = "
        "RF(t) - RF(t-1), what the motor map learns from, or RF itself (cnnav/rl/env.py); "
        "the -drf baselines always take drf")
    episode_actions: int | None = Field(
        None, ge=1, description="a training episode is truncated after this many actions "
        "[count]; null: test.max_actions")
    evaluation: Literal["both", "deterministic", "stochastic"] = Field(
        "both", description="how the compare plays a trained policy: its deterministic action "
        "(the column NAME), an action sampled from it (NAME-stoch), or both")
    curve_points: int = Field(
        5, ge=0, le=50, description="the learning-curve figure of compare --baselines: every "
        "learner tested on P0-P3 after this many equal shares of its budget (the last is the "
        "final model); 0 or 1: no curve [count]")
    ppo: PPOConfig = PPOConfig()
    sac: SACConfig = SACConfig()

    @model_validator(mode="before")
    @classmethod
    def _flat_ppo(cls, data: Any) -> Any:
        """A config written before SAC (``baseline.n_steps`` ...): its PPO keys move into
        ``baseline.ppo``."""
        if isinstance(data, dict):
            flat = {k: data[k] for k in PPOConfig.model_fields if k in data}
            if flat:
                data = {k: v for k, v in data.items() if k not in flat}
                ppo = data.get("ppo")
                data["ppo"] = ({**flat, **ppo} if isinstance(ppo, dict)
                               else flat if ppo is None else ppo)
        return data


#: the serial rates a P3-AT speaks (``--baud``; ``link.baud_search`` tries them all)
BAUD_RATES = (9600, 19200, 38400, 57600, 115200)


class LinkConfig(Frozen):
    """The link to a real Pioneer P3-AT (serial) or MobileSim (TCP): handshake, keep-alive,
    how an action is driven and judged complete, and where the target sensor comes from."""

    tcp_port: int = Field(8101, ge=1, le=65535, description="MobileSim port when --host has none")
    baud_search: bool = Field(
        False,
        description="if the robot does not answer at --baud, try 9600, 19200, 38400, 57600, "
        "115200 baud",
    )
    connect_timeout_s: float = Field(3.0, gt=0, le=60, description="TCP connect timeout [s]")
    sync_timeout_s: float = Field(
        0.5, gt=0, le=10, description="wait this long for the answer to each SYNC [s]"
    )
    sync_tries: int = Field(
        4, ge=1, le=20, description="handshake attempts before giving up [count]"
    )
    pulse_s: float = Field(
        0.25,
        gt=0,
        le=0.5,
        description="keep-alive: a PULSE whenever nothing was sent for this long (the robot "
        "stops after ~2 s without a command) [s]",
    )
    sip_timeout_s: float = Field(
        2.0, gt=0.2, le=30, description="no SIP for this long: the link is lost [s]"
    )
    speed_mm_s: int = Field(
        500,
        gt=0,
        le=1500,
        description="top translational speed of an action, at most the robot's TransVelTop "
        "(CONFIG); sent as SETV [mm/s]",
    )
    turn_deg_s: int = Field(
        180,
        gt=0,
        le=360,
        description="top rotational speed of an action, at most the robot's RotVelTop "
        "(CONFIG); sent as SETRV. The robot may turn slower (AMRISim's P3-AT: 43 deg/s at "
        "most): the control plans with the speed it measures [deg/s]",
    )
    accel_mm_s2: float | None = Field(
        None,
        gt=0,
        le=10000,
        description="translational acceleration; null: the robot's (its CONFIG packet's "
        "TransAccel, else 300); a value is sent (SETA) and overrides it [mm/s^2]",
    )
    decel_mm_s2: float | None = Field(
        None,
        gt=0,
        le=10000,
        description="translational deceleration the control brakes with; null: the robot's "
        "(CONFIG TransDecel, else 300); a value is sent (SETA -) and overrides it [mm/s^2]",
    )
    accel_deg_s2: float | None = Field(
        None,
        gt=0,
        le=10000,
        description="rotational acceleration; null: the robot's (CONFIG RotAccel, else 100); "
        "a value is sent (SETRA) and overrides it [deg/s^2]",
    )
    decel_deg_s2: float | None = Field(
        None,
        gt=0,
        le=10000,
        description="rotational deceleration; null: the robot's (CONFIG RotDecel, else 100); "
        "a value is sent (SETRA -) and overrides it [deg/s^2]",
    )
    lag_s: float | None = Field(
        None,
        ge=0,
        le=2,
        description="the robot acts on a command at most this long after it is sent; null: "
        "0.2 over TCP (AMRISim: 0.1-0.2 s), 0.05 over a serial port (the firmware acts on a "
        "command at once). The control plans each command for where the robot will be then, so a "
        "shorter lag stops it short (then it creeps on), never past the goal [s]",
    )
    min_speed_mm_s: float = Field(
        20.0,
        ge=0,
        le=200,
        description="creeping speed onto a goal the robot stopped short of (below it the robot "
        "may not move) [mm/s]",
    )
    min_turn_deg_s: float = Field(
        5.0, ge=0, le=60, description="creeping rotational speed onto a goal [deg/s]"
    )
    cycle_s: float = Field(
        0.1,
        gt=0,
        le=1,
        description="the robot's cycle (one SIP): a velocity command sent after a SIP drives "
        "it until the next one [s]",
    )
    heading_tol_deg: float = Field(
        2.0, gt=0, le=10, description="a rotation ends within this of its goal [deg]"
    )
    distance_tol_mm: float = Field(
        10.0, gt=0, le=100, description="a forward move ends within this of its goal [mm]"
    )
    still_mm_s: float = Field(
        15.0, gt=0, le=200, description="both wheel speeds below this: the robot is at rest [mm/s]"
    )
    stall_s: float = Field(
        1.0,
        gt=0,
        le=30,
        description="a rotation or move without progress for this long ends (STOP): blocked "
        "if the robot reported a stall and did not move, else a warning (oscillation, or "
        "not moving) [s]",
    )
    blocked_s: float = Field(
        0.5,
        gt=0,
        le=30,
        description="a rotation or move the robot reports stalled (stall bits) that makes no "
        "progress for this long is blocked (a real block: a contact): STOP [s]",
    )
    action_timeout_s: float = Field(
        10.0,
        gt=0,
        le=600,
        description="a rotation or a move gives up (STOP) after this plus twice its nominal "
        "duration [s]",
    )
    sonar_fresh_s: float = Field(
        1.0,
        ge=0,
        le=10,
        description="after a motion, wait at most this long for every sonar to report again [s]",
    )
    dist_conv: float | None = Field(
        None,
        gt=0,
        description="DistConvFactor override [mm/count]; default by subclass (p3at 0.465, "
        "p3at-sh 1.0)",
    )
    target_source: Literal["odometry", "hearing"] = Field(
        "odometry",
        description="target sensor: 'odometry' (odometry and the target's position in the arena "
        "file) or 'hearing' (the hearing board; not available)",
    )
    true_pose: bool = Field(
        True, description="MobileSim: Reading.pose is SIM_STAT's true pose (else odometry)"
    )
    set_pose: bool = Field(
        True, description="MobileSim: SIM_SET_POSE to the start pose at every reset"
    )

    @model_validator(mode="after")
    def _hearing(self) -> LinkConfig:
        if self.target_source == "hearing":
            raise ValueError(
                "target_source 'hearing' is not available: SPEC §9 gives no layout of the SIP's "
                "optional (analog) fields, so cnnav cannot read the hearing board; use 'odometry'"
            )
        return self


#: the config sections a learned model depends on -> fields of the section left out of its
#: digest: the stop rules say when learning ends, not what it learns (``cnnav learn --resume
#: RUN --set learning.max_actions=N`` continues a run with the same model)
MODEL_SECTIONS: dict[str, frozenset[str]] = {
    "rdcnn": frozenset(),
    "sensing": frozenset(),
    "learning": frozenset({"stop_sigma", "stop_window", "stop_targets", "max_actions"}),
    "behaviours": frozenset(),
}


#: fields added to a model section after model files were written -> their default: left out
#: of the section's digest while at that default, so those files still fit the config
DIGEST_ADDED_FIELDS: dict[str, dict[str, Any]] = {
    "sensing": {"inputs": "six", "monotone": False, "afferent": "negative"},
    "learning": {"weights": "clip", "weight_sum": 1.0, "targets": "places",
                 "target_clearance_m": 0.4, "phase_deg": 0.0, "signal": "drf"},
}


def _sha256(obj: Any) -> str:
    """sha256 of the canonical JSON of ``obj``."""
    blob = json.dumps(obj, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()


class ExperimentConfig(Frozen):
    """One experiment: every parameter of the model, the robot, the world and the phases."""

    seed: int = Field(0, ge=0, description="seed of the run's one numpy Generator")
    arena: str = Field(
        "three_rooms",
        description="a bundled arena's name (three_rooms, second_arena, third_arena, "
        "moving_target: no '/' "
        "and no .yaml suffix) or an arena file; a relative path is relative to the config file",
    )
    output_dir: str = Field("runs", description="where fresh run directories are created")
    checkpoint_every: int = Field(
        1000, ge=0, description="cnnav learn writes model.json and state.json every this many "
        "actions, so that --resume loses at most that many after a kill (0: only at the end) "
        "[actions]")
    rdcnn: RDCNNConfig = RDCNNConfig()
    sensing: SensingConfig = SensingConfig()
    learning: LearningConfig = LearningConfig()
    reward: RewardConfig = RewardConfig()
    behaviours: BehaviourConfig = BehaviourConfig()
    robot: RobotConfig = RobotConfig()
    sim: SimConfig = SimConfig()
    test: TestPhaseConfig = TestPhaseConfig()
    link: LinkConfig = LinkConfig()
    baseline: BaselineConfig = BaselineConfig()
    ceiling: CeilingConfig = CeilingConfig()

    def digest(self) -> str:
        """sha256 of the canonical JSON of the whole config (what logs record)."""
        return _sha256(self.model_dump(mode="json"))

    def model_digest(self) -> dict[str, str]:
        """sha256 of each section a learned model depends on (:data:`MODEL_SECTIONS`), what
        model files record: seed, output dir, arena paths, robot and phases are left out."""
        out = {}
        for name, skip in MODEL_SECTIONS.items():
            section = getattr(self, name)
            added = {f for f, default in DIGEST_ADDED_FIELDS.get(name, {}).items()
                     if getattr(section, f) == default}
            out[name] = _sha256(section.model_dump(mode="json", exclude=set(skip) | added))
        return out

    def to_yaml(self) -> str:
        """The resolved config, every default included, as YAML that loads back to the same."""
        return yaml_dump(self.model_dump(mode="json"))


# --------------------------------------------------------------------------- loading
Override = Annotated[str, "key.path=value"]


def _read_yaml(path: Path) -> dict[str, Any]:
    """A YAML file's top-level mapping: a regular file of at most 4 MB
    (:func:`cnnav.userfiles.read_text`), valid YAML that :func:`yaml_load` accepts."""
    text = read_text(path)
    try:
        data = yaml_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else None
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(located(path, where, f"YAML syntax error: {problem}")) from None
    except YamlRefused as exc:
        raise ConfigError(located(path, exc.key, exc.message)) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(located(path, None, "the top level must be a mapping of keys"))
    return data


def plain_data(data: Any) -> Any:
    """A copy of YAML data as JSON's types: keys as strings (a YAML key may be a number, a
    date, ...; ``1`` becomes ``"1"``, as JSON writes it), a value JSON has no type for (a
    date) as its text."""
    if isinstance(data, dict):
        return {k if isinstance(k, str) else _key_text(k): plain_data(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [plain_data(v) for v in data]
    if data is None or isinstance(data, str | int | float | bool):
        return data
    return str(data)


def _key_text(key: Any) -> str:
    return json.dumps(key) if key is None or isinstance(key, int | float | bool) else str(key)


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> tuple[dict[str, Any], list[str]]:
    """Apply ``key.path=value`` overrides (values parsed as YAML) to a copy of ``data``.

    Returns the new mapping and the list of overridden key paths, with the sections that an
    override created (``--set nosuch.key=1``: ``nosuch`` too), so that a problem found there
    is reported as one of ``--set``, not of the config file.
    """
    out = plain_data(data)
    paths = []
    for item in overrides:
        if "=" not in item:
            raise ConfigError(located("--set", item, "expected KEY.PATH=VALUE"))
        key, raw = item.split("=", 1)
        key = key.strip()
        parts = [p for p in key.split(".") if p]
        if not parts:
            raise ConfigError(located("--set", item, "empty key"))
        try:
            value = yaml_load(raw) if raw.strip() else ""
        except yaml.YAMLError:
            value = raw
        except YamlRefused as exc:
            raise ConfigError(located("--set", exc.within(key), exc.message)) from None
        node = out
        for i, part in enumerate(parts[:-1]):
            nxt = node.get(part)
            if nxt is None:
                nxt = node[part] = {}
                paths.append(".".join(parts[: i + 1]))
            if not isinstance(nxt, dict):
                raise ConfigError(
                    located("--set", ".".join(parts[: i + 1]), "is a value, not a section")
                )
            node = nxt
        node[parts[-1]] = value
        paths.append(".".join(parts))
    return out, paths


def validate_config(data: dict[str, Any], source: str | Path, overridden=()) -> ExperimentConfig:
    """Validate a raw mapping; errors name ``source`` (or ``--set`` for overridden keys)."""
    try:
        return validate_model(ExperimentConfig, data)
    except Invalid as exc:
        lines = []
        for key, msg in exc.problems:
            by_set = key is not None and any(
                key == p or key.startswith((p + ".", p + "[")) for p in overridden
            )
            lines.append(located("--set" if by_set else source, key, msg))
        raise ConfigError(*lines) from None


def load_config(path: str | Path | None = None, overrides: list[str] | None = None) -> ExperimentConfig:
    """Read, override and validate a config file.

    ``path=None`` means ``configs/default.yaml`` of the working directory, or, where there is
    none, the built-in defaults (``ExperimentConfig()``, the same values: a test checks it).
    Arena files (:data:`PATH_KEYS`) are resolved against the config file's directory, so the
    returned config is self-contained; bundled arenas' names are kept as they are.
    """
    p = Path(path) if path is not None else DEFAULT_CONFIG
    if path is None and not p.exists():
        data, overridden = apply_overrides({}, list(overrides or []))
        _resolve_paths(data, Path.cwd())
        return validate_config(data, "the built-in default config", overridden)
    data = _read_yaml(p)
    data, overridden = apply_overrides(data, list(overrides or []))
    _resolve_paths(data, p.parent)
    return validate_config(data, p, overridden)


def config_source(path: str | Path | None) -> str | Path:
    """What errors call the config ``path`` (None: configs/default.yaml of the working
    directory, or the built-in default config where there is none, as :func:`load_config`)."""
    if path is not None:
        return Path(path)
    return DEFAULT_CONFIG if DEFAULT_CONFIG.exists() else "the built-in default config"


def is_bundled_name(value: str | Path) -> bool:
    """True for the name of an arena (or a ceiling table) bundled in the package
    (``three_rooms``, see :func:`cnnav.arena.arena_file`), False for a file path: a name has
    no path separator and no ``.yaml`` / ``.yml`` / ``.json`` suffix."""
    text = str(value)
    return not any(sep and sep in text for sep in ("/", os.sep, os.altsep)) and not (
        text.endswith((".yaml", ".yml", ".json"))
    )


#: config values that are arenas: a file path is resolved against the config file's folder,
#: a bundled arena's name (see :func:`is_bundled_name`) is left as it is
PATH_KEYS = (("arena",), ("test", "second_arena"), ("test", "third_arena"),
             ("test", "moving_arena"))


#: config values that are files or bundled names: the arenas and the ceiling table
FILE_KEYS = (*PATH_KEYS, ("ceiling", "table"))


def _resolve_paths(data: dict[str, Any], base: Path) -> None:
    for key in FILE_KEYS:
        node, model = data, ExperimentConfig
        for part in key[:-1]:
            node = node.setdefault(part, {}) if isinstance(node, dict) else None
            model = model.model_fields[part].annotation
        if not isinstance(node, dict):
            continue
        value = node.get(key[-1], model.model_fields[key[-1]].default)
        if isinstance(value, str) and not is_bundled_name(value) and not Path(value).is_absolute():
            node[key[-1]] = str((base / value).resolve())


def config_schema() -> dict[str, Any]:
    """JSON Schema of the config file (for editor completion)."""
    return ExperimentConfig.model_json_schema()
