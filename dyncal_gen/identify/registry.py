# Structure names -> model classes, and loading/saving models as plain JSON.
"""Registry of identification structures.

``polynomial`` (also built as ``volterra``, the eq. 3.14 set), ``narx``,
``ssnn`` and ``hw``. A saved model is the JSON of ``model.to_dict()``; loading
refuses corrupt files and unknown structures with a :class:`UserInputError`.

Examples
--------
>>> make_model("volterra").settings.regressors
'volterra2'
>>> sorted(STRUCTURES)
['hw', 'narx', 'polynomial', 'ssnn']
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from ..errors import UserInputError
from ..fileio import write_json_atomic
from .base import FORMAT_VERSION, DynamicModel, MimoModel
from .hammerstein_wiener import HammersteinWiener
from .nnarx import NnarxModel
from .polynomial import PolynomialNarx
from .ssnn import SsnnModel

STRUCTURES = {"polynomial": PolynomialNarx, "narx": NnarxModel, "ssnn": SsnnModel, "hw": HammersteinWiener}
MODEL_CHOICES = ("volterra", "polynomial", "narx", "ssnn", "hw")
"""What ``make_model`` (and ``dyncal identify --model``) accepts."""


def structure_class(name: str, source: str = "model") -> type:
    """The model class registered under ``name``."""
    try:
        return STRUCTURES[name]
    except (KeyError, TypeError):
        raise UserInputError(f"unknown structure '{name}'; expected one of {', '.join(sorted(STRUCTURES))}",
                             source=source, field="structure") from None


def make_model(kind: str, options: dict | None = None) -> DynamicModel:
    """A fresh, unfitted model of ``kind`` (one of :data:`MODEL_CHOICES`) with settings ``options``.

    ``volterra`` is the polynomial structure with the eq. 3.14 regressor set and
    no term selection; ``options`` override any setting of the structure.
    """
    opts = dict(options or {})
    if kind == "volterra":
        opts = {"regressors": "volterra2", "selection": "none", **opts}
        kind = "polynomial"
    cls = structure_class(kind, source="model")
    names = {f.name for f in dataclasses.fields(cls.Settings)}
    unknown = sorted(set(opts) - names)
    if unknown:
        raise UserInputError(f"settings {unknown} do not apply to the {kind} structure; it takes "
                             f"{sorted(names)}", field="settings")
    return cls(cls.Settings(**opts))


def model_from_dict(d, source: str = "model"):
    """Rebuild a model (or a :class:`MimoModel`) from its JSON dict."""
    if not isinstance(d, dict) or "structure" not in d:
        raise UserInputError("not a dyncal model (expected an object with a 'structure' key)", source=source)
    if d.get("format_version") != FORMAT_VERSION:
        raise UserInputError(f"format_version {d.get('format_version')!r}; this dyncal reads "
                             f"{FORMAT_VERSION}", source=source, field="format_version")
    if d["structure"] == "mimo":
        models = d.get("models")
        if not isinstance(models, dict) or not models:
            raise UserInputError("MIMO model without sub-models", source=source, field="models")
        return MimoModel({k: model_from_dict(v, f"{source}[{k}]") for k, v in models.items()})
    return structure_class(d["structure"], source).from_dict(d, source=source)


def load_model(path: str | Path):
    """Read a model JSON file written by :func:`save_model`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserInputError("model file not found", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserInputError(f"cannot read the model file ({exc})", source=str(path)) from None
    try:
        d = json.loads(text)
    except json.JSONDecodeError as exc:
        raise UserInputError(f"corrupt model file: not valid JSON ({exc})", source=str(path)) from None
    return model_from_dict(d, source=str(path))


def save_model(model, path: str | Path) -> Path:
    """Write ``model.to_dict()`` atomically as key-sorted JSON (same model, same bytes)."""
    return write_json_atomic(path, model.to_dict())
