"""Files the program reads back hold data only: loading one never runs code.

A pickle runs whatever its writer put in it, and a checkpoint travels (the project ships π0s, a lab
hands its π0 to the rig that fine-tunes it, a plugin's checkpoints come from other people); a digest
beside the file only shows it is unchanged since whoever wrote both. So:

* **weights** go to ``model.safetensors`` (safetensors, as LeRobot and the Hugging Face hub keep them):
  a flat table of tensors and a JSON header, parsed without any code of the file's. A state dict's
  nesting, its few non-tensor leaves (an epoch counter) and its numpy arrays (robomimic keeps some)
  are described in the header's ``vantage_layout`` entry, so the state dict comes back as it was
  saved and its digest (:func:`vantage.training.state_digest`) is unchanged;
* **optimizer and training state** (Adam's moments, random streams, the loader's place) are written
  with ``torch.save`` as tensors in plain containers (numpy arrays as tagged byte tensors) and read
  with ``torch.load(weights_only=True)``, PyTorch's restricted unpickler that builds only tensors,
  numbers, strings and containers;
* **spool entries** (:mod:`vantage.spool`) are ``.npz`` files of arrays plus a JSON tree, read with
  ``allow_pickle=False``; the dataclasses a caller names are rebuilt from their fields.

What is not plain data is refused with :class:`UnsafeFile` and never loaded.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vantage.errors import VantageError

MODEL = "model.safetensors"
_LAYOUT = "vantage_layout"
_NDARRAY = "__ndarray__"


class UnsafeFile(VantageError):
    """A file that holds something other than plain data (a pickle that could run code)."""


# ------------------------------------------------------------------------------------------ weights


def _array_bytes(value: np.ndarray) -> Any:
    """A numeric numpy array's bytes as a uint8 tensor (any dtype, exactly; one byte for an empty array)."""
    import torch

    if value.dtype == object:
        raise ValueError("an object array is not plain data")
    return torch.frombuffer(bytearray(np.ascontiguousarray(value).tobytes()) or bytearray(1), dtype=torch.uint8)


def _array_from(raw: Any, dtype: str, shape: list[int]) -> np.ndarray:
    """The array :func:`_array_bytes` stored."""
    count = int(np.prod(shape, dtype=np.int64))
    return np.frombuffer(raw.numpy().tobytes(), dtype=np.dtype(dtype), count=count).reshape(shape).copy()


def _flatten(value: Any, path: str, tensors: dict[str, Any]) -> Any:
    """The layout node of ``value``; its tensors (and numpy arrays, as bytes) go to ``tensors``."""
    import torch

    if isinstance(value, torch.Tensor):
        key = path or "tensor"
        tensors[key] = value.detach().cpu().contiguous().clone()  # clone: safetensors refuses shared storage
        return {"t": key}
    if isinstance(value, np.ndarray):
        key = path or "array"
        tensors[key] = _array_bytes(value)
        return {"n": key, "dtype": value.dtype.str, "shape": list(value.shape)}
    if isinstance(value, dict):
        items = []
        for k, v in value.items():
            if not isinstance(k, str | int) or isinstance(k, bool):
                raise ValueError(f"{path}: key {k!r} is neither a string nor an integer")
            items.append([k, _flatten(v, f"{path}/{k}" if path else str(k), tensors)])
        return {"d": items}
    if isinstance(value, list | tuple):
        nodes = [_flatten(v, f"{path}/{i}" if path else str(i), tensors) for i, v in enumerate(value)]
        return {"l" if isinstance(value, list) else "u": nodes}
    if value is None or isinstance(value, bool | int | float | str):
        return {"v": value}
    if isinstance(value, np.generic):
        return {"v": value.item()}
    raise ValueError(f"{path}: a {type(value).__name__} is not plain data")


def _unflatten(node: Any, tensors: Any) -> Any:
    if "t" in node:
        return tensors.get_tensor(node["t"])
    if "n" in node:
        return _array_from(tensors.get_tensor(node["n"]), node["dtype"], node["shape"])
    if "d" in node:
        return {k: _unflatten(v, tensors) for k, v in node["d"]}
    if "l" in node:
        return [_unflatten(v, tensors) for v in node["l"]]
    if "u" in node:
        return tuple(_unflatten(v, tensors) for v in node["u"])
    if "v" in node:
        return node["v"]
    raise ValueError(f"unknown layout node {sorted(node)}")


def save_weights(state: Any, path: str | os.PathLike[str]) -> Path:
    """A state dict as safetensors, with its nesting in the header (the caller makes the write atomic:
    a checkpoint is written in a temporary folder, renamed when whole)."""
    from safetensors.torch import save_file

    tensors: dict[str, Any] = {}
    layout = _flatten(state, "", tensors)
    save_file(tensors, str(path), metadata={_LAYOUT: json.dumps(layout)})
    return Path(path)


def load_weights(path: str | os.PathLike[str], device: str = "cpu") -> Any:
    """The state dict :func:`save_weights` wrote, its tensors on ``device``; anything else is refused."""
    from safetensors import SafetensorError, safe_open

    try:
        with safe_open(str(path), framework="pt", device="cpu") as f:
            layout = json.loads((f.metadata() or {})[_LAYOUT])
            state = _unflatten(layout, f)
    except (SafetensorError, OSError, KeyError, ValueError, TypeError) as exc:
        message = str(exc).splitlines()[0][:100] if str(exc) else type(exc).__name__
        raise UnsafeFile(f"{path}: not a Vantage safetensors weights file ({message}): restore it or retrain") from None
    return _to_device(state, device)


_DESCEND = object()  # a leaf function's answer for a container: map its items instead


def _walk(value: Any, leaf: Any) -> Any:
    """``value`` with ``leaf`` applied top-down: its answer replaces a node, unless it is ``_DESCEND``,
    for which a dict, list or tuple is rebuilt from its items walked in turn."""
    out = leaf(value)
    if out is not _DESCEND:
        return out
    if isinstance(value, dict):
        return {k: _walk(v, leaf) for k, v in value.items()}
    if isinstance(value, list):
        return [_walk(v, leaf) for v in value]
    return tuple(_walk(v, leaf) for v in value)


def _is_container(value: Any) -> bool:
    return isinstance(value, dict | list | tuple)


def _to_device(value: Any, device: str) -> Any:
    import torch

    return _walk(value, lambda v: v.to(device) if isinstance(v, torch.Tensor) else _DESCEND if _is_container(v) else v)


# ------------------------------------------------------------------------ optimizer, training state


def _tag_array(value: Any) -> Any:
    """A numpy array as a tagged byte tensor (what the restricted unpickler can build); other leaves as they are."""

    if isinstance(value, np.ndarray):
        return {_NDARRAY: _array_bytes(value), "dtype": value.dtype.str, "shape": list(value.shape)}
    if isinstance(value, np.generic):
        return value.item()
    return _DESCEND if _is_container(value) else value


def _untag_array(value: Any) -> Any:
    if isinstance(value, dict) and _NDARRAY in value:
        return _array_from(value[_NDARRAY], value["dtype"], value["shape"])
    return _DESCEND if _is_container(value) else value


def save_state(value: Any, path: str | os.PathLike[str]) -> Path:
    """Tensors, numbers, strings, numpy arrays and their containers, for :func:`load_state` (the caller
    makes the write atomic, as for :func:`save_weights`)."""
    import torch

    torch.save(_walk(value, _tag_array), path)
    return Path(path)


def state_from_bytes(data: bytes, where: str, device: str = "cpu") -> Any:
    """:func:`load_state` of a file's bytes (``where`` names it in the error)."""
    import pickle

    import torch

    try:
        with warnings.catch_warnings():  # its note on a foreign pickle's protocol: the refusal below says enough
            warnings.simplefilter("ignore")
            value = torch.load(io.BytesIO(data), map_location=device, weights_only=True)
    except pickle.UnpicklingError as exc:
        first = str(exc).split(".")[0].splitlines()[0][:80]
        raise UnsafeFile(
            f"{where}: holds objects that are not plain data ({first}): refused, since loading it could run code"
        ) from None
    except (RuntimeError, EOFError, ValueError) as exc:
        raise UnsafeFile(f"{where}: unreadable ({str(exc).splitlines()[0][:80]}): restore it") from None
    return _walk(value, _untag_array)


def load_state(path: str | os.PathLike[str], device: str = "cpu") -> Any:
    """What :func:`save_state` wrote, through PyTorch's restricted unpickler; anything else is refused."""
    return state_from_bytes(Path(path).read_bytes(), str(path), device)


# ------------------------------------------------------------------------------------ spool entries


def _plain(value: Any, arrays: list[np.ndarray], types: dict[str, type]) -> Any:
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            raise ValueError("an object array is not plain data")
        arrays.append(value)
        return {"__array__": len(arrays) - 1}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        name = type(value).__name__
        if types.get(name) is not type(value):
            raise ValueError(f"a {name} is not among the spool's types")
        fields = {f.name: _plain(getattr(value, f.name), arrays, types) for f in dataclasses.fields(value)}
        return {"__dataclass__": name, "fields": fields}
    if isinstance(value, dict):
        return {"__dict__": [[_plain(k, arrays, types), _plain(v, arrays, types)] for k, v in value.items()]}
    if isinstance(value, tuple):
        return {"__tuple__": [_plain(v, arrays, types) for v in value]}
    if isinstance(value, list):
        return [_plain(v, arrays, types) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise ValueError(f"a {type(value).__name__} is not plain data")


def _rebuilt(node: Any, arrays: Any, types: dict[str, type]) -> Any:
    if isinstance(node, list):
        return [_rebuilt(v, arrays, types) for v in node]
    if not isinstance(node, dict):
        return node
    if "__array__" in node:
        return arrays[f"a{int(node['__array__'])}"]
    if "__dataclass__" in node:
        cls = types.get(node["__dataclass__"])
        if cls is None:
            raise ValueError(f"a {node['__dataclass__']} is not among the spool's types")
        return cls(**{k: _rebuilt(v, arrays, types) for k, v in node["fields"].items()})
    if "__dict__" in node:
        return {_rebuilt(k, arrays, types): _rebuilt(v, arrays, types) for k, v in node["__dict__"]}
    if "__tuple__" in node:
        return tuple(_rebuilt(v, arrays, types) for v in node["__tuple__"])
    raise ValueError(f"unknown node {sorted(node)}")


def plain_bytes(value: Any, types: Sequence[type] = ()) -> bytes:
    """``value`` (arrays, numbers, strings, containers and dataclasses of ``types``) as ``.npz`` bytes."""
    arrays: list[np.ndarray] = []
    tree = _plain(value, arrays, {t.__name__: t for t in types})
    buffer = io.BytesIO()
    entries = {f"a{i}": a for i, a in enumerate(arrays)}
    np.savez_compressed(buffer, tree=np.frombuffer(json.dumps(tree).encode(), dtype=np.uint8), **entries)
    return buffer.getvalue()


def from_plain_bytes(data: bytes, types: Sequence[type] = ()) -> Any:
    """What :func:`plain_bytes` wrote; a pickled array, an unknown type or a damaged file is a ValueError."""
    with np.load(io.BytesIO(data), allow_pickle=False) as arrays:
        tree = json.loads(arrays["tree"].tobytes().decode())
        return _rebuilt(tree, arrays, {t.__name__: t for t in types})
