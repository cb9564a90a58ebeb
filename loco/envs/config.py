"""Typed defaults of the env configs: every key of a loco env, its type, default and meaning.

Each dataclass is one env piece; a task's config is the pieces it reads. A piece that is off
until set (the assist, a curriculum) is an untyped field naming its dataclass (``piece``
metadata: Hydra cannot assign a command line's dict to a typed optional node), checked
here when it is set. Hydra composes
``env=<name>`` onto its task's schema (`register`: ``conf/env/*.yaml`` name it in their
defaults list), so ``--cfg job`` shows every key and a misspelt one is an error; the env
factory (`validated`) fills in the same defaults for a config given as a plain dict (tests,
``gymnasium.make`` keyword arguments, run folders written before a key existed) and names
an unknown key in one line.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException


@dataclass
class RewardConfig:
    """The reward vector: terms by name (`loco.rewards`) and their weights."""

    terms: dict[str, float] = field(default_factory=dict)
    """term name -> weight; the env's reward is their weighted sum, the vector is kept too."""
    normalise: list[str] = field(default_factory=list)
    """terms divided by the sum of their weights (paper 004 Eq. 8)."""


@dataclass
class AssistAdaptConfig:
    """The assist's self-paced schedule (`loco.envs.assist`, `loco.envs.curriculum`)."""

    target_steps: float | None = None
    """a window whose mean episode length reaches this many control steps lowers the scale."""
    target_m: float | None = None
    """or: whose mean forward metres reach this (walk tasks); give one of the two."""
    step: float = 0.1
    """how far the scale moves per judged window."""
    window: int = 10
    """finished episodes per judgement."""
    raise_below: float | None = None
    """a window's mean under this raises the scale again (up to its start); null: never."""


@dataclass
class AssistConfig:
    """Springs and dampers on named joints (a training assist; `loco.envs.assist`)."""

    scale: float = 1.0
    """factor on every stiffness and damping (0: off)."""
    stiffness: dict[str, float] = field(default_factory=dict)
    """joint -> N/m or N m/rad at scale 1."""
    damping: dict[str, float] = field(default_factory=dict)
    """joint -> N s/m or N m s/rad at scale 1."""
    adapt: Any = field(default=None, metadata={"piece": AssistAdaptConfig})
    """lower the scale as the policy learns (AssistAdaptConfig; null: a fixed assist)."""
    draw: list[float] | None = None
    """[lo, hi]: each episode's assist is scale x U(lo, hi) (null: scale)."""
    fade_s: float | None = None
    """each episode's assist fades to 0 over this many seconds (null: constant)."""


@dataclass
class StartCurriculumConfig:
    """Self-paced lower bound of a start scale (`loco.envs.tasks.start_curriculum`)."""

    target_m: float | None = None
    """metres forward a band episode must go (required)."""
    start: float | None = None
    """where the bound begins (null: the top of the paced range)."""
    rate: float = 0.5
    """fraction of a window that must reach target_m to lower the bound."""
    raise_below: float | None = None
    """a window's fraction under this raises the bound again (null: never)."""
    step: float = 0.05
    """how far the bound moves per judged window; also the width of the judged band."""
    window: int = 20
    """band episodes per judgement."""
    focus: float = 0.5
    """fraction of starts drawn in the band [lo, lo + step], the rest over [lo, hi]."""
    paces: str = "blend"
    """blend (the pose, reference_init_blend) or velocity (reference_init_vel_scale)."""
    judge_at: list[float] | None = None
    """[lo, hi]: only band episodes whose other start scale lies here are judged."""


@dataclass
class HeadingCurriculumConfig:
    """Self-paced widening of the targets' heading range (`loco.envs.tasks.heading_curriculum`)."""

    start: float = 0.0
    """fraction of the difficulty's heading range drawn from at first (0: straight ahead)."""
    target: float = 0.9
    """an episode passes when its mean cos(travel direction, direction to the target) does."""
    rate: float = 0.5
    """fraction of a window that must pass to widen the range by step."""
    raise_below: float | None = None
    """a window's fraction under this narrows the range by step again (null: never)."""
    step: float = 0.1
    """how far the range's fraction moves per judged window."""
    window: int = 20
    """finished episodes per judgement."""
    min_speed: float = 0.3
    """m/s: steps slower than this (or with the pelvis below the upright gate) are not judged."""


@dataclass
class ImitationConfig:
    """Tracking of the reference gait cycle (paper 002 Eq. 3.3; `GaitTracker`)."""

    joints: list[str] | None = None
    """joints tracked (null: the six sagittal hip/knee/ankle joints)."""
    alpha_pos: float = 10.0
    """1/rad^2 in exp(-alpha_pos * mean squared angle error) (assumed; not in paper 002)."""
    alpha_vel: float = 0.1
    """s^2/rad^2 in exp(-alpha_vel * mean squared velocity error) (assumed)."""
    phase0: float = 0.0
    """gait phase of a standing start."""
    max_error: float | None = None
    """rad: end an episode whose RMS joint error exceeds it (DeepMimic; null: never)."""
    error_window: float = 0.0
    """s: that error is the smallest over reference phases this near the clock."""
    onset_s: float = 0.0
    """s over which the target eases in from a start's own pose (0: off)."""
    speed: float = 1.242
    """m/s the imitation_speed term asks for (the reference cycle's mean pelvis speed)."""
    speed_tau: float = 0.5
    """s over which the pelvis speed is averaged for imitation_speed."""
    alpha_speed: float = 4.0
    """(s/m)^2 in imitation_speed's exp(-alpha (v - v_ref)^2)."""


@dataclass
class TaskConfig:
    """What every loco MuJoCo task reads: the body, its scene, the worlds, the episode."""

    name: str = "task"
    """the env's name in logs and run folders."""
    factory: str = "loco.envs.mujoco_batch:make_loco_env"
    """module:function building the TorchRL env."""
    task: str = "stand"
    """stand | walk | amputee_walk (`loco.envs.tasks.TASKS`)."""
    body: str = "gait14dof22musc"
    """assets/models/bodies/<body>.yaml, or the path of your own body YAML."""
    terrain: str = "flat"
    """a key of the body YAML's mjcf: map (flat | uneven)."""
    mjcf: str | None = None
    """a scene file to use instead of the body's (bring your own model)."""
    foot_contact: dict[str, Any] | None = None
    """e.g. {condim: 4, friction: [0.8, 0.02, 0.0001]} on the feet (`loco.envs.foot_contact`)."""
    max_qvel: float = 200.0
    """|qvel| above this ends a world's episode as unstable."""
    obs_exclude: list[str] = field(default_factory=list)
    """observation groups left out of `observation`."""
    obs_norm: bool = False
    """standardise observations by fixed task statistics (`loco.envs.obs_norm`; not in papers)."""
    obs_norm_steps: int = 200
    """random-excitation control steps those statistics are taken over."""
    num_worlds: int = 1
    """worlds stepped per env (batch [N]): N frames per env step."""
    physics_threads: int = 1
    """threads stepping the worlds (mj_step releases the GIL: 2 uses two cores in one
    process); 1 with a per-world assist (assist.draw / fade_s)."""
    control_dt: float = 0.01
    """s per action (physics substeps = control_dt / the model's timestep)."""
    max_episode_steps: int = 1000
    """control steps before an episode is truncated."""
    fall_height: float = 0.6
    """m: a pelvis below this ends the episode (terminated)."""
    init_noise: float = 0.0
    """rad: uniform joint-angle noise at reset."""
    reward: RewardConfig = field(default_factory=RewardConfig)
    """the reward vector (a preset of conf/env/reward/)."""
    assist: Any = field(default=None, metadata={"piece": AssistConfig})
    """a training assist (AssistConfig, conf/env/assist/; null: none)."""


@dataclass
class StartConfig:
    """Reference state initialisation: starts mid-gait (`loco.envs.tasks.reference_start`)."""

    reference_init: float = 0.0
    """probability that a reset starts at a drawn phase of the reference cycle."""
    reference_init_speed: float = 1.2
    """m/s of the pelvis at such a start, with reference_init_plant false."""
    reference_init_plant: bool = True
    """the pelvis moves so the stance foot stands still (false: at reference_init_speed)."""
    reference_init_vel_scale: Any = 1.0
    """scale of the start's velocities, or [lo, hi] drawn per start (0: at rest)."""
    reference_init_blend: Any = 1.0
    """fraction of the way from the standing pose to the reference pose, or [lo, hi]."""
    reference_init_vel_blend: bool = True
    """velocities scale with the blend too (false: blend 0 is the standing pose moving)."""
    reference_init_phase: Any = field(default_factory=lambda: [0.0, 1.0])
    """the cycle fraction a start's phase is drawn from, [lo, hi] (may wrap past 1)."""
    reference_init_pelvis: bool = False
    """the pelvis at the measured roll, pitch, yaw and rates of the start phase."""
    reference_init_blend_adapt: Any = field(default=None,
                                            metadata={"piece": StartCurriculumConfig})
    """pace the blend's (or speed's) lower bound toward standing (StartCurriculumConfig;
    null: fixed ranges)."""
    gait_reference: str | None = None
    """the gait cycle's file (null: `loco.data.reference`'s measured cycle)."""
    gait_reference_array: Any = None
    """or the cycle inline: {names, positions [T, J], velocities [T, J]} at control_dt."""
    observe_phase: bool = False
    """add a `phase` observation group (sin, cos of the gait clock)."""
    imitation: ImitationConfig = field(default_factory=ImitationConfig)
    """how the reference gait is tracked (the imitation_* terms)."""


@dataclass
class StandConfig(TaskConfig):
    """Stand (paper 004 section 2.1)."""

    name: str = "stand"
    task: str = "stand"
    max_episode_steps: int = 500


@dataclass
class WalkConfig(StartConfig, TaskConfig):
    """Walk (paper 000 section 2.1; osim-rl L2M2019 semantics), with mid-gait starts and
    gait imitation (not in paper 000) available."""

    name: str = "walk"
    task: str = "walk"
    difficulty: int = 1
    """0: constant 1.4 m/s; 1: target straight ahead; 2: +-90 deg; 3: +-180 deg, 2 targets."""
    sink_r: list[float] = field(default_factory=lambda: [5.0, 5.0])
    """m: [lo, hi] distance of each new target (osim-rl draws 5-7; paper 000: 5)."""
    target_reach_m: float | None = None
    """m: a target counts as reached (and the next is drawn) once the pelvis comes this near;
    null: L2M2019's rule, staying within 0.3 m of it for 2-4 s."""
    target_heading_adapt: Any = field(default=None, metadata={"piece": HeadingCurriculumConfig})
    """widen the targets' heading range from straight ahead as the walker follows them
    (HeadingCurriculumConfig; difficulty 2 or 3; null: the difficulty's whole range)."""
    field_spacing: float = 0.5
    """m between the 11 x 11 observed target-field points (osim-rl's code: 1.0)."""
    parts: dict[str, str] = field(default_factory=lambda: {
        "pelvis": "pelvis", "head": "head", "foot_l": "toes_l", "foot_r": "toes_r"})
    """the body and site names the Eq. 11 terms read."""
    imu_reference: str | None = None
    """the pelvis IMU trace for the imu_* terms (null: `loco.data.reference`'s)."""
    imu_reference_array: Any = None
    """or that trace inline, [T, 3] roll, pitch, yaw in rad at 100 Hz."""
    observe_target: bool = False
    """add `v_tgt_here`, the target velocity at the pelvis in the body frame."""
    step_upright: float = 0.9
    """fraction of the reset pelvis height above which forward terms are paid."""


@dataclass
class WalkL2M2019Config(WalkConfig):
    """Walk with osim-rl L2M2019Env's semantics where they differ from walk's
    (`loco.envs.tasks.walk_l2m2019`): its action order, fibre muscle observations, field,
    reward timing, round rules, start pose and defaults."""

    name: str = "walk_l2m2019"
    task: str = "walk_l2m2019"
    difficulty: int = 3
    """osim-rl's default: round 2 (targets at +-180 deg, 2 targets, 2,500 steps)."""
    sink_r: list[float] = field(default_factory=lambda: [5.0, 7.0])
    """m: [lo, hi] distance of each new target (osim-rl's 5-7)."""
    field_spacing: float = 1.0
    """m between the observed target-field points (osim-rl's code: 1.0)."""
    max_episode_steps: int | None = None
    """null: osim-rl's 1,000 steps, 2,500 at difficulty 3."""
    muscle_obs: str = "fibre"
    """fibre: force / Fmax, length and velocity / l_opt of the fibres (osim-rl's);
    mtu: MuJoCo's normalised musculotendon quantities (walk's)."""
    fibre_params: str | None = None
    """the muscle parameter table (null: assets/models/reference/l2m2019_fibres.json)."""


@dataclass
class AmputeeWalkConfig(StartConfig, TaskConfig):
    """AmputeeWalk (paper 002) on the transfemoral amputee."""

    name: str = "amputee_walk"
    task: str = "amputee_walk"
    body: str = "transfemoral_amputee"
    max_qvel: float = 500.0
    num_worlds: int = 64
    """worlds stepped per env (not in paper 002): 64 on 2 physics threads train
    `+algo=ppo_imitation` 5.8x faster than one world on 2 cores, updates and evaluations
    included; GAE runs along each world's own time axis."""
    physics_threads: int = 2
    """threads stepping the worlds (mj_step releases the GIL; 1 with a per-world assist)."""


SCHEMAS: dict[str, type] = {"stand": StandConfig, "walk": WalkConfig,
                            "walk_l2m2019": WalkL2M2019Config,
                            "amputee_walk": AmputeeWalkConfig}


@dataclass
class GymConfig:
    """Any gymnasium id through TorchRL's GymEnv (`loco.envs.gym`)."""

    name: str = "gym"
    """the env's name in logs and run folders."""
    factory: str = "loco.envs.gym:make_gym_env"
    """module:function building the TorchRL env."""
    id: str = "Pendulum-v1"
    """the gymnasium id (e.g. Hopper-v5; a loco/... id runs a loco task as one world)."""
    kwargs: dict[str, Any] = field(default_factory=dict)
    """keyword arguments of gymnasium.make."""
    max_episode_steps: int | None = None
    """null: the gymnasium default."""
    obs_norm: bool = False
    """ObservationNorm with statistics from random steps."""
    obs_norm_steps: int = 1000
    """random steps those statistics are taken over."""


@dataclass
class ExosuitCostConfig:
    """Paper 003 Eq. 10: stage cost c = state * eps_s + emg * eps_e."""

    state: float = 1.0
    """weight of the gait-state error eps_s."""
    emg: float = 1.0
    """weight of the EMG error eps_e."""


@dataclass
class ExosuitTcpConfig:
    """A device process speaking loco/envs/exosuit/PROTOCOL.md."""

    host: str = "127.0.0.1"
    """the device's address."""
    port: int = 7878
    """its port."""
    timeout_s: float = 2.0
    """s per reply; a late reply counts as a lost link."""
    reconnect_attempts: int = 3
    """reconnections tried before the run stops."""
    reconnect_backoff_s: float = 0.2
    """s between them."""


@dataclass
class ExosuitConfig:
    """Paper 003's soft knee exosuit: one env step is one gait sample (`loco.envs.exosuit`)."""

    name: str = "exosuit"
    """the env's name in logs and run folders."""
    factory: str = "loco.envs.exosuit.env:make_exosuit_env"
    """module:function building the TorchRL env."""
    device: str = "surrogate"
    """surrogate (NOT a validated human model) | tcp (a device process)."""
    participant: int = 1
    """surrogate participants 1-5 (Table 3); sent to a tcp device."""
    strides_per_sample: int = 5
    """consecutive strides averaged into one gait sample (Appendix E)."""
    max_episode_steps: int = 30
    """gait samples per online session (Appendix E)."""
    max_link_loss_s: float = 10.0
    """s a device link may stay lost (every sample a repeat) before the run stops with an
    error, the safe command sent."""
    assist: bool = True
    """false: always the safe no-inflation command (the baseline)."""
    pressure_kpa: float = 206.8
    """commanded inflation pressure; the safety layer caps it at 206.8."""
    cost: ExosuitCostConfig = field(default_factory=ExosuitCostConfig)
    """the stage cost's weights."""
    tcp: ExosuitTcpConfig = field(default_factory=ExosuitTcpConfig)
    """the device link, with device: tcp."""


# Env configs Hydra composes onto a schema but whose factories read them as given.
OTHER_SCHEMAS: dict[str, type] = {"gym": GymConfig, "exosuit": ExosuitConfig}


def register() -> None:
    """Put the schemas in Hydra's ConfigStore as ``env/schema/<task>`` (idempotent)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    for name, schema in {**SCHEMAS, **OTHER_SCHEMAS}.items():
        cs.store(group="env/schema", name=name, node=schema)


def validated(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """``cfg`` on its task's schema: every default filled in, an unknown key refused."""
    task = str(cfg.get("task"))
    schema = SCHEMAS.get(task)
    if schema is None:
        raise KeyError(f"env.task={task!r} is not a task; choose from {sorted(SCHEMAS)}")
    data = OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else dict(cfg)
    return _typed(schema, _builtin(data), "env", task)


def validated_as(schema: type, cfg: Mapping[str, Any], name: str) -> dict[str, Any]:
    """``cfg`` on ``schema`` (an env without a task, e.g. `ExosuitConfig`), as `validated`."""
    data = OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else dict(cfg)
    return _typed(schema, _builtin(data), "env", name)


def _builtin(value: Any) -> Any:
    """numpy scalars and arrays as Python numbers and lists (what a config holds)."""
    if isinstance(value, Mapping):
        return {k: _builtin(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_builtin(v) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, str):  # numpy
        return value.tolist()
    return value


def _typed(schema: type, data: Any, path: str, task: str) -> dict[str, Any]:
    """``data`` merged onto ``schema``'s defaults, its set pieces checked the same way."""
    try:
        merged = OmegaConf.to_container(OmegaConf.merge(OmegaConf.structured(schema), data),
                                        resolve=True)
    except OmegaConfBaseException as e:
        key = f"{path}.{e.full_key}" if getattr(e, "full_key", None) else path
        raise KeyError(f"{key}: {str(e).splitlines()[0]} (the {task} task's keys are in "
                       "loco/envs/config.py; check the spelling)") from None
    for f in fields(schema):
        piece = f.metadata.get("piece")
        if piece is not None and merged.get(f.name) is not None:
            merged[f.name] = _typed(piece, merged[f.name], f"{path}.{f.name}", task)
        elif is_dataclass(f.default_factory() if callable(f.default_factory) else f.default):
            merged[f.name] = _typed(type(getattr(schema(), f.name)), merged[f.name],
                                    f"{path}.{f.name}", task)
    return merged


def defaults(schema: type, prefix: str = "") -> dict[str, Any]:
    """Dotted key -> default of every field of ``schema``, nested pieces flattened (an
    optional piece's too: the defaults its keys take once it is set)."""
    out: dict[str, Any] = {}
    for f in fields(schema):
        value = getattr(schema(), f.name)
        piece = f.metadata.get("piece")
        if is_dataclass(value):
            out.update(defaults(type(value), f"{prefix}{f.name}."))
        elif piece is not None:
            out[f"{prefix}{f.name}"] = value
            out.update(defaults(piece, f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = value
    return out


def field_docs(schema: type) -> dict[str, str]:
    """Field name -> the docstring under it in the class body (inherited ones included)."""
    import ast
    import inspect

    out: dict[str, str] = {}
    for cls in reversed(schema.__mro__[:-1]):
        tree = ast.parse(inspect.getsource(cls))
        body = tree.body[0].body
        for node, after in zip(body, body[1:]):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                    and isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                    and isinstance(after.value.value, str)):
                out[node.target.id] = " ".join(after.value.value.split())
    return out


def markdown() -> str:
    """docs/config.md: every env key of every task, with its default and meaning."""
    pieces = [TaskConfig, StartConfig, ImitationConfig, RewardConfig, AssistConfig,
              AssistAdaptConfig, StartCurriculumConfig, HeadingCurriculumConfig]
    lines = ["# Env config keys", "",
             "Generated from `loco/envs/config.py` by `python -m loco.envs.config > "
             "docs/config.md`; `python -m loco.train +algo=... env=<name> --cfg job` prints "
             "a composed config with every key.", ""]
    lines += ["| task (`env.task`) | schema | pieces |", "|---|---|---|"]
    for name, schema in SCHEMAS.items():
        bases = [b.__name__ for b in schema.__mro__[1:-1]]
        lines.append(f"| `{name}` | `{schema.__name__}` | {', '.join(bases) or '-'} |")
    lines += ["", "`env=gym` and `env=exosuit` compose onto `GymConfig` and `ExosuitConfig`."]
    for schema in pieces + list(SCHEMAS.values()) + [GymConfig, ExosuitConfig,
                                                     ExosuitCostConfig, ExosuitTcpConfig]:
        docs = field_docs(schema)
        own = [f for f in fields(schema) if f.name in vars(schema).get("__annotations__", {})]
        lines += ["", f"## `{schema.__name__}`", "", " ".join(schema.__doc__.split()), "",
                  "| key | default | meaning |", "|---|---|---|"]
        for f in own:
            value = getattr(schema(), f.name)
            shown = "(see its section)" if is_dataclass(value) else f"`{value!r}`"
            meaning = docs.get(f.name, "(as in the piece it overrides)").replace("|", "\\|")
            lines.append(f"| `{f.name}` | {shown.replace('|', chr(92) + '|')} | {meaning} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
