"""The learned estimator: the published approach, a small numpy MLP.

As in the ModTen paper: the input is the normalised debiased field (3 values), the output the
joint's unit direction d = (sin λ cos θ, sin λ sin θ, cos λ) (no azimuth wrap), the loss the
cosine distance 1 − d̂·d, trained on one joint's rig wobble (labels from gravity) and reused
for every joint.  The paper's network ([1078, 222, 212, 346], GELU, AdamW, found by a 10 h
search) is far larger than three numbers in need; here two tanh layers of :data:`WIDTH`
trained by Adam in a few seconds.  Optionally a per-joint correction: a 3×3 map of the output
direction fitted by least squares on that joint's short calibration wobble.

ONNX export (:meth:`LearnedEstimator.export_onnx`) needs the ``onnx`` package; without it the
method says so.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..conventions import angles_from_direction
from ..errors import ParameterError

__all__ = ["LearnedEstimator", "train_mlp", "WIDTH"]

WIDTH = 48


def _forward(params, x):
    W1, b1, W2, b2, W3, b3 = params
    h1 = np.tanh(x @ W1 + b1)
    h2 = np.tanh(h1 @ W2 + b2)
    return h1, h2, h2 @ W3 + b3


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def train_mlp(inputs, targets, *, epochs: int = 150, batch: int = 256, lr: float = 3e-3,
              seed: int = 0, width: int = WIDTH):
    """Train the MLP (inputs (m, 3) normalised fields, targets (m, 3) unit directions) with
    the cosine loss; returns the parameter list and the final training loss."""
    x = np.asarray(inputs, float)
    y = np.asarray(targets, float)
    rng = np.random.default_rng(seed)
    sizes = [(3, width), (width, width), (width, 3)]
    params = []
    for a, b in sizes:
        params += [rng.normal(0, 1 / np.sqrt(a), (a, b)), np.zeros(b)]
    m1 = [np.zeros_like(p) for p in params]
    m2 = [np.zeros_like(p) for p in params]
    step = 0
    beta1, beta2 = 0.9, 0.999
    n = x.shape[0]
    loss = np.nan
    for epoch in range(epochs):
        order = rng.permutation(n)
        rate = lr * 0.5 * (1 + np.cos(np.pi * epoch / epochs))       # cosine schedule
        for s in range(0, n, batch):
            idx = order[s:s + batch]
            xb, yb = x[idx], y[idx]
            h1, h2, out = _forward(params, xb)
            norm = np.linalg.norm(out, axis=1, keepdims=True)
            u = out / norm
            cos = np.sum(u * yb, axis=1, keepdims=True)
            loss = float(np.mean(1 - cos))
            # d(1 − u·y)/d out = −(y − (u·y) u)/|out|
            g3 = -(yb - cos * u) / norm / len(idx)
            gW3, gb3 = h2.T @ g3, g3.sum(0)
            g2 = (g3 @ params[4].T) * (1 - h2 ** 2)
            gW2, gb2 = h1.T @ g2, g2.sum(0)
            g1 = (g2 @ params[2].T) * (1 - h1 ** 2)
            gW1, gb1 = xb.T @ g1, g1.sum(0)
            grads = [gW1, gb1, gW2, gb2, gW3, gb3]
            step += 1
            for i, g in enumerate(grads):
                m1[i] = beta1 * m1[i] + (1 - beta1) * g
                m2[i] = beta2 * m2[i] + (1 - beta2) * g * g
                mh = m1[i] / (1 - beta1 ** step)
                vh = m2[i] / (1 - beta2 ** step)
                params[i] = params[i] - rate * mh / (np.sqrt(vh) + 1e-8)
    _, _, out = _forward(params, x)
    final = float(np.mean(1 - np.sum(_unit(out) * y, axis=1)))
    return params, final if np.isfinite(final) else loss


@dataclass
class LearnedEstimator:
    """An MLP from the normalised field to the joint direction, with per-joint corrections.

    Attributes
    ----------
    params : list of ndarray
        Weights and biases of the three layers.
    corrections : dict
        1-based joint -> 3×3 map of the output direction.
    train_loss : float
        Final cosine loss on the training set.
    """

    params: list
    corrections: dict = field(default_factory=dict)
    train_loss: float = float("nan")

    name = "learned"

    @classmethod
    def fit(cls, fields, directions, **options) -> "LearnedEstimator":
        """Train on debiased fields (m, 3) and label directions (m, 3)."""
        f = np.asarray(fields, float)
        params, loss = train_mlp(_unit(f), _unit(np.asarray(directions, float)), **options)
        return cls(params, {}, loss)

    def raw(self, fields) -> np.ndarray:
        """The network's direction (m, 3), before a joint's correction."""
        return _unit(_forward(self.params, _unit(np.asarray(fields, float)))[2])

    def fit_correction(self, joint: int, fields, directions) -> None:
        """Fit joint ``joint``'s 3×3 output map on its calibration wobble."""
        d = self.raw(fields)
        W, *_ = np.linalg.lstsq(d, _unit(np.asarray(directions, float)), rcond=None)
        self.corrections[int(joint)] = W.T

    def estimate(self, fields, joints, *, describe=None):
        """Joint estimates (the same result type as the physics estimator's; no covariance)."""
        from .physics_estimator import JointEstimates
        f = np.asarray(fields, float)
        joints = np.asarray(joints, int)
        d = self.raw(f)
        for j, W in self.corrections.items():
            sel = joints == j
            d[sel] = _unit(d[sel] @ W.T)
        theta, lam = angles_from_direction(d)
        q = np.column_stack([-lam * np.sin(theta), lam * np.cos(theta)])
        n = f.shape[0]
        return JointEstimates(joints.copy(), theta, lam, q, np.full((n, 2, 2), np.nan),
                              np.full(n, np.nan), np.ones(n, bool), "evaluated", 1, self.name)

    def to_dict(self) -> dict:
        return {"width": int(self.params[0].shape[1]),
                "params": [p.tolist() for p in self.params],
                "corrections": {str(k): v.tolist() for k, v in self.corrections.items()},
                "train_loss": self.train_loss}

    @classmethod
    def from_dict(cls, d: dict) -> "LearnedEstimator":
        params = [np.asarray(p, float) for p in d["params"]]
        if len(params) != 6 or params[0].shape[0] != 3 or params[4].shape[1] != 3:
            raise ParameterError("the learned estimator's layers are not 3 → … → 3")
        return cls(params, {int(k): np.asarray(v, float)
                            for k, v in d.get("corrections", {}).items()},
                   float(d.get("train_loss", np.nan)))

    def export_onnx(self, path) -> None:
        """Write the network (normalised field → raw direction) as an ONNX model.

        Raises
        ------
        ParameterError
            Without the ``onnx`` package (``pip install onnx``).
        """
        try:
            import onnx
            from onnx import TensorProto, helper, numpy_helper
        except ImportError:
            raise ParameterError("ONNX export needs the onnx package, which is not "
                                 "installed (pip install onnx)") from None
        names = ["W1", "b1", "W2", "b2", "W3", "b3"]
        inits = [numpy_helper.from_array(p.astype(np.float32), n)
                 for p, n in zip(self.params, names)]
        nodes = [helper.make_node("MatMul", ["x", "W1"], ["a1"]),
                 helper.make_node("Add", ["a1", "b1"], ["z1"]),
                 helper.make_node("Tanh", ["z1"], ["h1"]),
                 helper.make_node("MatMul", ["h1", "W2"], ["a2"]),
                 helper.make_node("Add", ["a2", "b2"], ["z2"]),
                 helper.make_node("Tanh", ["z2"], ["h2"]),
                 helper.make_node("MatMul", ["h2", "W3"], ["a3"]),
                 helper.make_node("Add", ["a3", "b3"], ["d"])]
        graph = helper.make_graph(
            nodes, "modten_sensing", [helper.make_tensor_value_info("x", TensorProto.FLOAT,
                                                                    [None, 3])],
            [helper.make_tensor_value_info("d", TensorProto.FLOAT, [None, 3])], inits)
        from ..files import atomic_write
        atomic_write(path, helper.make_model(graph).SerializeToString(), force=True)
        del onnx
