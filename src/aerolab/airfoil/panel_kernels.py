"""Compiled assembly of the panel method's system matrix (see `aerolab.airfoil.panel`).

Imported by the panel solver on its first solve (it imports Numba). The machine code is cached
next to this file, so later processes only load it.
"""

from __future__ import annotations

import math

from numba import njit

from aerolab.airfoil.vecmath import atan2, log_positive

_JIT = {"cache": True, "nogil": True, "error_model": "numpy", "fastmath": {"contract"}}


@njit(**_JIT)
def system(at, x, y, sharp, work):
    """The whole transposed system matrix of one contour into ``at``, shape ``(N+1, N+1)``.

    ``at[k, i]`` is the coefficient of unknown ``k`` (sheet strength at node ``k``, ``k = N`` the
    stream-function constant times ``4 pi``) in equation ``i``: the stream function at node ``i``
    times ``4 pi`` for ``i < N``, the Kutta condition ``gamma_0 + gamma_{N-1} = 0`` for ``i = N``.
    The surface panels come from `assemble`, an open trailing edge's panel from `te_panel`; for a
    ``sharp`` trailing edge the equation of node N-1 (a repeat of node 0) becomes the smoothness
    condition: the second differences of the sheet strength at the two trailing-edge nodes add
    up to zero. ``work`` is scratch of shape ``(10, N)``.

    Returns the number of coincident node pairs and the shortest panel length.
    """
    n = x.size
    m = n - 1
    coincident, shortest, gap = assemble(at, x, y, work)
    for k in range(n):
        at[n, k] = -1.0
        at[k, n] = 0.0
    at[n, n] = 0.0
    at[0, n] = 1.0
    at[m, n] = 1.0
    if gap:
        te_panel(at, x, y, work[9], work[8])
    if sharp:
        for k in range(n + 1):
            at[k, m] = 0.0
        at[0, m], at[1, m], at[2, m] = 1.0, -2.0, 1.0
        at[m, m], at[m - 1, m], at[m - 2, m] = -1.0, 2.0, -1.0
    return coincident, shortest


@njit(**_JIT)
def assemble(at, x, y, work):
    """Surface-panel coefficients of the transposed system ``at`` of one contour.

    ``at[k, i]`` (``k, i < N``) is the coefficient of the sheet strength at node ``k`` in the
    stream function (times ``4 pi``) at node ``i``: panel ``k``'s weight ``w0`` plus panel
    ``k-1``'s weight ``w1``. Panel ``k`` runs from node ``k`` to node ``k+1`` with unit tangent
    ``(tx, ty)`` and length ``L``; the field node ``i`` has panel coordinates ``xl = r1 . t``,
    ``yl = t x r1``, ``xm = xl - L``. With ``l = ln r**2`` and ``Q = r**2 ln r**2`` at the
    panel's two ends and ``dth = atan2(-L yl, r1**2 - L xl)`` the angle the panel subtends:

    - ``I0 = xl l1 - xm l2 - 2 L - 2 yl dth`` (twice the integral of ``ln r`` over the panel),
    - ``I1 = (xl (I0 + L) + (Q2 - Q1) / 2) / L - L / 2`` (twice the integral of
      ``(s / L) ln r``, ``s`` measured from node ``k``),

    and ``w0 = I0 - I1``, ``w1 = I1``. ``r**2`` is taken as 1 between a node and itself and, for
    a closed trailing edge, between the first and last node, so that ``ln r`` and ``r**2 ln r``
    count as their limit 0 there.

    One pass over the panels: each row of ``r**2`` and ``ln r**2`` (node ``k+1`` to every node)
    is made in the loop that uses it and kept for the next panel, so nothing of size ``N**2``
    but ``at`` is written. ``work`` is scratch of shape ``(10, N)``; on return ``work[8]`` and
    ``work[9]`` hold ``ln r**2`` from the first and the last node (for `te_panel`).

    Returns the number of coincident node pairs, the shortest panel length and whether the
    trailing edge has a gap.
    """
    n = x.size
    m = n - 1
    tx, ty, length, carry = work[0], work[1], work[2], work[3]
    q1, l1, q2, l2 = work[4], work[5], work[6], work[7]
    shortest = math.inf
    for k in range(m):
        dx = x[k + 1] - x[k]
        dy = y[k + 1] - y[k]
        length[k] = math.sqrt(dx * dx + dy * dy)
        shortest = min(shortest, length[k])
        tx[k] = dx / length[k]
        ty[k] = dy / length[k]
    gap = (x[m] - x[0]) ** 2 + (y[m] - y[0]) ** 2 > 0.0
    coincident = 0
    x0, y0 = x[0], y[0]
    for i in range(n):  # node 0's row
        dx = x[i] - x0
        dy = y[i] - y0
        r2 = dx * dx + dy * dy
        limit = i == 0 or (i == m and not gap)
        coincident += (r2 <= 0.0) & (not limit)
        r2 = 1.0 if limit else r2
        q1[i] = r2
        l1[i] = log_positive(r2)
        work[8, i] = l1[i]
        carry[i] = 0.0
    for k in range(m):
        k1 = k + 1
        xk, yk, xn, yn = x[k], y[k], x[k1], y[k1]
        txk, tyk, lk = tx[k], ty[k], length[k]
        inv = 1.0 / lk
        closing = k1 == m and not gap
        row = at[k]
        for i in range(n):
            dxn = x[i] - xn
            dyn = y[i] - yn
            r2n = dxn * dxn + dyn * dyn
            limit = i == k1 or (closing and i == 0)
            coincident += (r2n <= 0.0) & (not limit)
            r2n = 1.0 if limit else r2n
            ln = log_positive(r2n)
            dx = x[i] - xk
            dy = y[i] - yk
            xl = dx * txk + dy * tyk
            yl = dy * txk - dx * tyk
            r2 = q1[i]
            lo = l1[i]
            dth = atan2(-lk * yl, r2 - xl * lk)
            i0 = xl * lo - (xl - lk) * ln - 2.0 * lk - 2.0 * yl * dth
            i1 = ((i0 + lk) * xl + 0.5 * (r2n * ln - r2 * lo)) * inv - 0.5 * lk
            row[i] = (i0 - i1) + carry[i]
            carry[i] = i1
            q2[i] = r2n
            l2[i] = ln
        q1, q2 = q2, q1
        l1, l2 = l2, l1
    for i in range(n):
        at[m, i] = carry[i]
        work[9, i] = l1[i]  # ln r**2 from node N-1, the last row made
    return coincident, shortest, gap


@njit(**_JIT)
def te_panel(at, x, y, l1, l2):
    """Add the trailing-edge panel (node N-1 to node 0) of an open trailing edge to ``at``.

    The panel carries a constant source ``sigma = (s x t) gamma_TE`` and a constant vortex
    ``(s . t) gamma_TE``, with ``s`` the bisector of the trailing-edge angle, ``t`` the panel's
    unit vector and ``gamma_TE = (gamma_0 - gamma_{N-1}) / 2``. In panel coordinates ``(xt, yt)``
    of the field node (``xtm = xt - lt``), with ``l1, l2 = ln r**2`` from its two ends:
    twice the vortex integral ``I0 = xt l1 - xtm l2 - 2 lt - 2 yt dth`` as for the surface
    panels, and twice the source integral ``J = 2 (xt ph1 - xtm ph2) + yt (l1 - l2)``, with the
    source angles ``ph`` measured so that the branch cut points downstream, out of the body.
    """
    n = x.size
    m = n - 1
    ex, ey = x[0] - x[m], y[0] - y[m]
    lt = math.hypot(ex, ey)
    ttx, tty = ex / lt, ey / lt
    ux, uy = x[0] - x[1], y[0] - y[1]  # bisector of the trailing-edge angle, downstream
    vx, vy = x[m] - x[m - 1], y[m] - y[m - 1]
    un, vn = math.hypot(ux, uy), math.hypot(vx, vy)
    sx, sy = ux / un + vx / vn, uy / un + vy / vn
    sn = math.hypot(sx, sy)
    sx, sy = sx / sn, sy / sn
    c_src = sx * tty - sy * ttx  # s x t
    c_vor = sx * ttx + sy * tty  # s . t
    for i in range(n):
        px, py = x[i] - x[m], y[i] - y[m]
        xt = px * ttx + py * tty
        yt = py * ttx - px * tty
        xtm = xt - lt
        dth = atan2(-lt * yt, xt * xtm + yt * yt)
        i0t = xt * l1[i] - xtm * l2[i] - 2.0 * lt - 2.0 * yt * dth
        jt = 2.0 * (xt * atan2(-xt, yt) - xtm * atan2(-xtm, yt)) + yt * (l1[i] - l2[i])
        coef = 0.5 * (c_src * jt - c_vor * i0t)  # 4 pi times the stream function per gamma_TE
        at[0, i] += coef
        at[m, i] -= coef
