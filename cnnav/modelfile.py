"""Model files (``model.json``): what learning produces, in a versioned JSON format.

Format ``cnnav-model`` version 2::

    {"format": "cnnav-model", "version": 2,
     "config_digest": {"rdcnn": "<sha256>", "sensing": ..., "learning": ..., "behaviours": ...},
     "sensing": {"names": ["F", "L", "R", "T", "O", "P"], "theta": [[...bins], x6], "m": 0.5},
     "patterns": [{"code": 52274, "k": [k_o, k_a, k_p], "sigma": 1.0, "b": 0.0,
                   "count": 3, "first_step": 10, "last_step": 99}, ...]}

``config_digest`` holds a sha256 of each config section the model depends on
(:meth:`cnnav.config.ExperimentConfig.model_digest`); a model is used only with a config whose
sections match (:func:`check_model`). ``config_digest`` may be left out (a hand-written model),
and ``patterns`` may be empty (a model holding only sensing-neuron step amplitudes is enough for
``cnnav basins --model``).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from cnnav.errors import CnnavError, ConfigError, Invalid, located, validate_model
from cnnav.model.rdcnn import STIMULUS_NAMES
from cnnav.runs import DIED, atomic_write_text, read_manifest, still_running
from cnnav.userfiles import read_json

if TYPE_CHECKING:
    from cnnav.config import ExperimentConfig

MODEL_FORMAT = "cnnav-model"
MODEL_VERSION = 2
CEILING_FORMAT = "cnnav-ceiling"
CEILING_VERSION = 1


class _Strict(BaseModel):
    #: every number finite: JSON has no NaN, but Python's json reads a bare ``NaN``
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class PatternEntry(_Strict):
    """One entry of the pattern vector (SPEC §5)."""

    code: int = Field(ge=0, le=65535, description="16-bit pattern code")
    k: tuple[float, float, float] = Field(description="behaviour weights (k_o, k_a, k_p)")
    sigma: float = Field(ge=0, description="exploration std [weight]")
    b: float = Field(0.0, description="DRF baseline b_q [reward]")
    count: int = Field(0, ge=0, description="times used [count]")
    first_step: int = Field(0, ge=0, description="step of first occurrence [action]")
    last_step: int = Field(0, ge=0, description="step of last occurrence (occurrence lag) [action]")
    phase: float = Field(0.0, ge=-180, le=180, description="action phase phi_q added to A_F "
                         "(learning.phase_deg) [deg]")


class SensingState(_Strict):
    """Learned sensing neurons: step amplitudes theta (6 x bins) and the noise width m."""

    names: tuple[str, ...] = Field(STIMULUS_NAMES, description="stimulus order")
    theta: tuple[tuple[float, ...], ...] = Field(description="step amplitudes [state]")
    m: float = Field(0.5, ge=0, description="current half-width of the afferent noise [state]")

    @field_validator("names")
    @classmethod
    def _names(cls, v):
        if tuple(v) != STIMULUS_NAMES:
            raise ValueError(f"must be {list(STIMULUS_NAMES)}")
        return v

    @field_validator("theta")
    @classmethod
    def _theta(cls, v):
        if len(v) != len(STIMULUS_NAMES):
            raise ValueError(f"needs one row per stimulus (6), got {len(v)}")
        widths = {len(r) for r in v}
        if len(widths) != 1 or 0 in widths:
            raise ValueError("every row needs the same, non-zero number of bins")
        return v


class ModelFile(_Strict):
    """A saved model: sensing neurons and the pattern vector."""

    format: str = Field(MODEL_FORMAT)
    version: int = Field(MODEL_VERSION)
    config_digest: dict[str, str] | None = Field(
        None, description="sha256 per config section the model depends on"
    )
    sensing: SensingState
    patterns: tuple[PatternEntry, ...] = ()

    @field_validator("format")
    @classmethod
    def _format(cls, v):
        if v != MODEL_FORMAT:
            raise ValueError(f"not a cnnav model file (format {v!r}, expected {MODEL_FORMAT!r})")
        return v

    @field_validator("version")
    @classmethod
    def _version(cls, v):
        if v != MODEL_VERSION:
            raise ValueError(f"unsupported model version {v} (this cnnav reads {MODEL_VERSION})")
        return v


class CeilingFile(_Strict):
    """A ceiling table (``cnnav ceiling``; :mod:`cnnav.model.ceiling`): the weights k per
    context of the stimuli, found by a black-box search in ``arena``.

    ``front_m``, ``phase_deg``: the contexts' bin edges [m], [deg] (increasing); ``k``: one
    (k_o, k_a, k_p) in [0, 1] per context; ``settings_digest``: sha256 of the config sections
    the search's episodes depended on (:func:`ceiling_digest`); ``search``: how it was found
    (method, seeds, budget, scores), for the record."""

    format: str = Field(CEILING_FORMAT)
    version: int = Field(CEILING_VERSION)
    arena: str = Field(description="the arena the table was searched in")
    front_m: tuple[float, ...] = Field(description="front range bin edges [m]")
    phase_deg: tuple[float, ...] = Field(description="|target phase| bin edges [deg]")
    k: tuple[tuple[float, float, float], ...] = Field(description="(k_o, k_a, k_p) per context")
    settings_digest: dict[str, str] | None = None
    search: dict | None = None

    @field_validator("format")
    @classmethod
    def _format(cls, v):
        if v != CEILING_FORMAT:
            raise ValueError(f"not a cnnav ceiling file (format {v!r}, expected "
                             f"{CEILING_FORMAT!r})")
        return v

    @field_validator("version")
    @classmethod
    def _version(cls, v):
        if v != CEILING_VERSION:
            raise ValueError(f"unsupported ceiling version {v} (this cnnav reads "
                             f"{CEILING_VERSION})")
        return v

    @field_validator("front_m", "phase_deg")
    @classmethod
    def _increasing(cls, v):
        if any(b <= a for a, b in zip(v, v[1:], strict=False)) or any(e < 0 for e in v):
            raise ValueError("bin edges must be >= 0 and increasing")
        return v

    @field_validator("k")
    @classmethod
    def _unit(cls, v):
        if any(not 0.0 <= w <= 1.0 for row in v for w in row):
            raise ValueError("every weight must lie in [0, 1]")
        return v

    @model_validator(mode="after")
    def _rows(self) -> CeilingFile:
        from cnnav.model.ceiling import n_contexts

        want = n_contexts(self.front_m, self.phase_deg)
        if len(self.k) != want:
            raise ValueError(f"k: {len(self.k)} rows, but the bins make {want} contexts")
        return self


#: the config sections a ceiling's episodes depend on (it neither perceives nor learns)
CEILING_SECTIONS = ("behaviours", "robot", "sim")


def ceiling_digest(config: ExperimentConfig) -> dict[str, str]:
    """sha256 of each section of :data:`CEILING_SECTIONS` (what a ceiling file records)."""
    from cnnav.config import _sha256

    return {name: _sha256(getattr(config, name).model_dump(mode="json"))
            for name in CEILING_SECTIONS}


#: the bundled ceiling tables: cnnav/ceilings/NAME.json, package data (``cnnav ceiling``)
CEILINGS_DIR = "ceilings"


def bundled_ceilings() -> tuple[str, ...]:
    """Names of the ceiling tables shipped in the package."""
    folder = resources.files("cnnav") / CEILINGS_DIR
    return tuple(sorted(f.name[: -len(".json")] for f in folder.iterdir()
                        if f.name.endswith(".json")))


def load_ceiling(value: str | Path) -> CeilingFile:
    """Read and validate a ceiling file: a bundled table by name (``three_rooms``) or a file
    (a path has a '/' or a .json suffix; a run directory means its ``ceiling.json``)."""
    from cnnav.config import is_bundled_name

    if is_bundled_name(value):
        ref = resources.files("cnnav") / CEILINGS_DIR / f"{value}.json"
        if not ref.is_file():
            raise ConfigError(located(value, None, "no bundled ceiling table of that name "
                                      f"(bundled: {', '.join(bundled_ceilings()) or 'none'}); "
                                      "a file path needs a '/' or a .json suffix"))
        with resources.as_file(ref) as path:
            return _read_ceiling(path)
    p = Path(value)
    return _read_ceiling(p / "ceiling.json" if p.is_dir() else p)


def _read_ceiling(p: Path) -> CeilingFile:
    return _read_file(p, CeilingFile, "ceiling file")


def ceiling_text(ceiling: CeilingFile) -> str:
    """The text of a ceiling file."""
    return _file_text(ceiling)


def resolve_model_path(path: str | Path) -> Path:
    """A run directory means its ``model.json`` (a directory named ``*.json`` is the file
    it was meant to be, refused as not a file, not read as ``.../model.json/model.json``)."""
    p = Path(path)
    return p / "model.json" if p.is_dir() and p.suffix != ".json" else p


def check_finished_run(model: str | Path) -> None:
    """Refuse ``--model RUN`` when RUN has no readable ``manifest.json`` (missing, cut
    short, damaged: nothing says what made that model), or when the learn run in it is
    still running or died (its model.json is then a checkpoint); ``--model RUN/model.json``
    takes the file as it is."""
    p = Path(model)
    if not p.is_dir() or p.suffix == ".json":
        return
    m = read_manifest(p)
    if m is None:
        why = ("has a manifest.json that cannot be read (cut short or damaged)"
               if (p / "manifest.json").exists() else "has no manifest.json")
        raise CnnavError(f"--model {model}: {why}, so nothing says it is a finished learn "
                         f"run; pass {p / 'model.json'} to use that file as it is")
    if m.get("command") != "learn":
        return
    if who := still_running(m):
        why = f"is still running ({who})"
    elif m.get("status") == DIED:
        why = "died (its process is gone)"
    else:
        return
    raise CnnavError(f"--model {model}: the learn run {why}, so its model.json is only its "
                     f"last checkpoint; `cnnav learn --resume {model}` finishes it, or pass "
                     f"{p / 'model.json'} to test that checkpoint")


def load_model(path: str | Path, config: ExperimentConfig | None = None) -> ModelFile:
    """Read and validate a model file (or a run directory holding ``model.json``); with a
    ``config``, also check that the model was learned with it (:func:`check_model`)."""
    p = resolve_model_path(path)
    model = _read_model(p)
    if config is not None:
        check_model(model, config, p)
    return model


def check_model(model: ModelFile, config: ExperimentConfig, path: str | Path,
                hint: str | None = None) -> None:
    """Raise :class:`ConfigError` naming ``path`` unless ``model`` fits ``config``: the config
    sections it was learned with (its ``config_digest``, if it has one) and the SN bins.

    ``hint`` ends the digest message; default: rerun with the model's run ``config.yaml``.
    """
    p = Path(path)
    problems = []
    bins = len(model.sensing.theta[0])
    if bins != config.sensing.bins:
        problems.append(f"sensing.theta: the model has {bins} SN bins, this config "
                        f"{config.sensing.bins} (sensing.bins)")
    if model.config_digest is not None:
        ours = config.model_digest()
        differ = [name for name, digest in ours.items() if model.config_digest.get(name) != digest]
        if differ:
            names = ", ".join(differ)
            which = f"sections {names} differ" if len(differ) > 1 else f"section {names} differs"
            problems.append(f"learned with a different config ({which} from this config)")
    if problems:
        run_config = p.parent / "config.yaml"
        if hint is None and run_config.is_file():
            hint = f"rerun with --config {run_config}"
        # one line: the SN bins (when they differ) are what the digest's difference means
        raise ConfigError(located(p, None, "; ".join(problems + ([hint] if hint else []))))


def _read_json(p: Path, what: str) -> dict:
    """The JSON object of the regular file ``p`` (a ``what``: :func:`cnnav.userfiles.read_json`),
    or a ConfigError naming it."""
    data = read_json(p, missing=f"{what} not found")
    if not isinstance(data, dict):
        raise ConfigError(located(p, None, "the top level must be a JSON object"))
    return data


def _read_file(p: Path, schema: type[BaseModel], what: str):
    """The JSON file ``p`` as a ``schema`` (a model or a ceiling file); ConfigError naming
    ``p`` and every key that is wrong otherwise."""
    data = _read_json(p, what)
    try:
        return validate_model(schema, data)
    except Invalid as exc:
        raise ConfigError(*exc.located(p)) from None


def _file_text(file: BaseModel) -> str:
    """The text a model or ceiling file is written as (one-space indented JSON)."""
    return file.model_dump_json(indent=1) + "\n"


def _read_model(p: Path) -> ModelFile:
    return _read_file(p, ModelFile, "model file")


def model_text(model: ModelFile) -> str:
    """The text of a model file."""
    return _file_text(model)


def save_model(model: ModelFile, path: str | Path) -> Path:
    """Write a model file atomically."""
    return atomic_write_text(Path(path), model_text(model))
