"""The generated kernels over numpy arrays: ``shoal.kernels.two_link.regular_spring(params, **arrays)``.

``params`` is a dict of parameter values by name (those not given take the model file's typical
values) or a sequence in declaration order. Each keyword is one of the kernel's inputs, an array
or a number; arrays broadcast against each other. The result is a dict of arrays, one per
output, in the broadcast shape.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from . import _shoal
from ._shoal import KernelError


class Kernel:
    """One generated kernel of one model."""

    def __init__(self, model: dict, info: dict) -> None:
        self.model = model["name"]
        self.name = info["name"]
        self.kind = info["kind"]
        self.ops = info["ops"]
        self.inputs: list[str] = list(info["inputs"])
        self.outputs: list[str] = list(info["outputs"])
        self._params = model["parameters"]
        self.__doc__ = (
            f"{info['doc']}\n\nInputs: {', '.join(self.inputs)}.\nOutputs: {', '.join(self.outputs)}.\n"
            f"Parameters: {', '.join(p['name'] for p in self._params)}."
        )

    def _param_values(self, params: Mapping[str, float] | Sequence[float] | None) -> list[float]:
        names = [p["name"] for p in self._params]
        if params is None:
            return [float(p["typical"]) for p in self._params]
        if isinstance(params, Mapping):
            unknown = sorted(set(params) - set(names))
            if unknown:
                raise KernelError(
                    f"model `{self.model}` has no parameter {', '.join(map(repr, unknown))} (its parameters: {', '.join(names)})"
                )
            return [float(params.get(p["name"], p["typical"])) for p in self._params]
        return [float(v) for v in params]

    def __call__(self, params: Mapping[str, float] | Sequence[float] | None = None, **arrays: Any) -> dict[str, np.ndarray]:
        missing = [n for n in self.inputs if n not in arrays]
        extra = sorted(set(arrays) - set(self.inputs))
        if missing or extra:
            raise KernelError(
                f"kernel `{self.model}.{self.name}` takes {', '.join(self.inputs)}"
                + (f"; missing: {', '.join(missing)}" if missing else "")
                + (f"; unknown: {', '.join(extra)}" if extra else "")
            )
        cols = np.broadcast_arrays(*[np.asarray(arrays[n], dtype=np.float64) for n in self.inputs])
        shape = cols[0].shape if cols else ()
        flat = [np.ascontiguousarray(c).reshape(-1) for c in cols]
        outs = _shoal.call_kernel(self.model, self.name, self._param_values(params), flat)
        return {n: o.reshape(shape) for n, o in zip(self.outputs, outs)}

    def __repr__(self) -> str:
        return f"<kernel {self.model}.{self.name}({', '.join(self.inputs)}) -> {', '.join(self.outputs)}>"


class ModelKernels:
    """The kernels of one model, as attributes."""

    def __init__(self, model: dict) -> None:
        self._model = model
        self._kernels = {k["name"]: Kernel(model, k) for k in model["kernels"]}
        self.__doc__ = model["doc"]

    def __getattr__(self, name: str) -> Kernel:
        try:
            return self._kernels[name]
        except KeyError:
            raise AttributeError(
                f"model `{self._model['name']}` has no kernel `{name}` (its kernels: {', '.join(self._kernels)})"
            ) from None

    def __dir__(self) -> list[str]:
        return list(self._kernels)


_models = {m["name"]: m for m in __import__("json").loads(_shoal.models_json())}


def __getattr__(name: str) -> ModelKernels:
    try:
        return ModelKernels(_models[name])
    except KeyError:
        raise AttributeError(f"no model `{name}` (the models: {', '.join(_models)})") from None


def __dir__() -> list[str]:
    return list(_models)
