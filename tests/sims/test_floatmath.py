"""sims.floatmath: the float arithmetic of the core's model functions, bit for bit."""

from __future__ import annotations

import operator

import numpy as np
import pytest

from sims.floatmath import FLOAT, Mat, Vec
from vineplan import kinematics, statics

OPS = [operator.add, operator.sub, operator.mul, operator.truediv]


@pytest.mark.parametrize("n", [1, 2, 3, 4])
@pytest.mark.parametrize("op", OPS, ids=lambda op: op.__name__)
def test_vector_arithmetic_is_the_elementwise_float_arithmetic(n, op):
    # the written-out paths for two and three elements give the very floats of the
    # element-by-element operation, operands in their order, vector or scalar
    rng = np.random.default_rng(n)
    a, b = rng.normal(size=n).tolist(), rng.normal(size=n).tolist()
    s = float(rng.normal())
    va, vb = Vec(a), Vec(b)
    assert op(va, vb) == tuple(op(x, y) for x, y in zip(a, b))
    assert op(va, tuple(b)) == tuple(op(x, y) for x, y in zip(a, b))
    assert op(va, s) == tuple(op(x, s) for x in a)
    if op is not operator.truediv:
        assert op(s, va) == tuple(op(s, x) for x in a)
        assert op(tuple(b), va) == tuple(op(y, x) for x, y in zip(a, b))
    assert isinstance(op(va, vb), Vec) and isinstance(op(va, s), Vec)
    with pytest.raises(ValueError):
        op(va, Vec(b + [1.0]))


@pytest.mark.parametrize("shape", [(3, 2), (2, 3), (3, 3), (2, 2)])
def test_matrix_transpose_and_product(shape):
    rng = np.random.default_rng(sum(shape))
    m = rng.normal(size=shape)
    mat = Mat(tuple(map(tuple, m.tolist())))
    assert mat.T == tuple(map(tuple, m.T.tolist()))
    v = rng.normal(size=shape[1]).tolist()
    # the sum taken in order from 0.0, as the generic loop takes it
    expected = []
    for row in m.tolist():
        acc = 0.0
        for x, y in zip(row, v):
            acc += x * y
        expected.append(acc)
    assert mat @ v == tuple(expected)
    with pytest.raises(ValueError):
        mat @ (v + [1.0])


def test_model_functions_on_floats_agree_with_numpy(robot):
    # the one model, run on floats: the numbers numpy gives (to rounding)
    th, be = 0.2, -0.35
    lengths, jac = kinematics.tendon_lengths_and_jacobian(robot, th, be, FLOAT)
    ref_l, ref_j = kinematics.tendon_lengths_and_jacobian(robot, th, be)
    assert np.allclose(lengths, ref_l, rtol=0, atol=1e-15)
    assert np.allclose(np.array(jac), ref_j, rtol=0, atol=1e-15)
    tensions, gravity = (1.5, 0.0, 0.2), (0.0, -9.80665, 0.0)
    q = statics.equilibrium_residual(robot, th, be, tensions, gravity, xp=FLOAT, jacobian=jac)
    assert np.allclose(q, statics.equilibrium_residual(robot, th, be, tensions, gravity),
                       rtol=0, atol=1e-14)
