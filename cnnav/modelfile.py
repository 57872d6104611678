"""Model files (``model.json``): what learning produces, in a versioned JSON format.

Format ``cnnav-model`` version 1::

    {"format": "cnnav-model", "version": 1, "config_digest": "<sha256 of the config>",
     "sensing": {"names": ["F", "L", "R", "T", "O", "P"], "theta": [[...bins], x6], "m": 0.5},
     "patterns": [{"code": 52274, "k": [k_o, k_a, k_p], "sigma": 1.0, "b": 0.0,
                   "count": 3, "first_step": 10, "last_step": 99}, ...]}

``patterns`` may be empty (a model holding only sensing-neuron step amplitudes is enough for
``cnnav basins --model``).
"""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from cnnav.errors import ConfigError, located, pydantic_problems
from cnnav.model.rdcnn import STIMULUS_NAMES
from cnnav.runs import atomic_write_text

MODEL_FORMAT = "cnnav-model"
MODEL_VERSION = 1


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class PatternEntry(_Strict):
    """One entry of the pattern vector (SPEC §5)."""

    code: int = Field(ge=0, le=65535, description="16-bit pattern code")
    k: tuple[float, float, float] = Field(description="behaviour weights (k_o, k_a, k_p)")
    sigma: float = Field(ge=0, description="exploration std [weight]")
    b: float = Field(0.0, description="DRF baseline b_q [reward]")
    count: int = Field(0, ge=0, description="times used [count]")
    first_step: int = Field(0, ge=0, description="step of first occurrence [action]")
    last_step: int = Field(0, ge=0, description="step of last occurrence (occurrence lag) [action]")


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
    config_digest: str | None = None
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


def resolve_model_path(path: str | Path) -> Path:
    """A run directory means its ``model.json``."""
    p = Path(path)
    return p / "model.json" if p.is_dir() else p


def load_model(path: str | Path) -> ModelFile:
    """Read and validate a model file (or a run directory holding ``model.json``)."""
    p = resolve_model_path(path)
    if not p.exists():
        raise ConfigError(located(p, None, "model file not found"))
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(located(p, f"line {exc.lineno}", f"not valid JSON: {exc.msg}")) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(located(p, None, f"cannot read: {exc}")) from None
    if not isinstance(data, dict):
        raise ConfigError(located(p, None, "the top level must be a JSON object"))
    try:
        return ModelFile.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(*pydantic_problems(exc, p)) from None


def save_model(model: ModelFile, path: str | Path) -> Path:
    """Write a model file atomically."""
    return atomic_write_text(Path(path), model.model_dump_json(indent=1) + "\n")
