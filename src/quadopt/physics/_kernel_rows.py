"""The checker's margin rows written by the compiled evaluator itself, in the checker's layout.

Every point evaluation of the checker turns the nominal inputs (thrust, rotor forces, cos(roll),
and with motor lag the command terms) into the slack of each bound and two singularity monitors
(:func:`quadopt.checking._rows._slack_rows`, the numpy form, which the fallback without a
compiler uses). On a shared machine the dozen small array operations of that step cost as much as
the kernel call before it, once per evaluation; here the same arithmetic runs in C inside the
kernel's loop and writes ``(K - 1, rows, n)`` directly (derivative k of row r at sample i).

Row order (the checker's ``MarginRows``): thrust max, min (eq. 13), rotor 1..4 max, min (eq. 12),
with motor lag rotor 1..4 command max, min, then the squared thrust and the squared attitude
monitor. The arithmetic is the numpy form's operation by operation (``f_max - f`` at k = 0, ``-f'``
after; ``sqrt(f_max) r - u``; ``x^2``, ``2 x x'``, ``2 (x'^2 + x x'')``), each rounded on its own,
so both give the same doubles (tested).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: Bound rows without / with motor lag; two monitor rows follow them.
BOUNDS = (10, 18)


def row_count(lag: bool) -> int:
    """Rows per derivative level: the bounds and the two monitors."""
    return BOUNDS[lag] + 2


def limit_params(vehicle: Any) -> np.ndarray:
    """``[4 f_max, 4 f_min, f_max, f_min, sqrt(f_max), sqrt(f_min)]`` of a vehicle, m/s^2 (and
    sqrt(m/s^2)): what the rows subtract."""
    return np.array([vehicle.thrust_max, vehicle.thrust_min, vehicle.f_max, vehicle.f_min,
                     math.sqrt(vehicle.f_max), math.sqrt(vehicle.f_min)])


def rows_wrapper(order: int, layout: Any, f: Any, n_in: int, n_yaw: int) -> str:
    """C of ``quadopt_rows_<order>(i0, i1, n, d, y, p, lim, out)``: the kernel ``f``
    (``quadopt_rb_<order>``, outputs in the ``layout``'s columns, derivative level after level) at
    samples i0..i1-1 of n, four at a time through ``quadopt_eval_lanes_<order>``
    (:mod:`quadopt.physics._kernel_lanes`, the same doubles), its rows written to
    ``out[(k R + r) n + i]``."""
    width, levels = layout.width, order - 1
    rows = row_count(layout.lag)
    nb = BOUNDS[layout.lag]
    thrust, cos_roll = layout.thrust, layout.cos_roll
    m0 = layout.motors.start
    lag = ""
    if layout.lag:
        c0, r0 = layout.commands.start, layout.roots.start
        lag = f"""
      for (int j = 0; j < 4; ++j) {{
        o[(10 + 2 * j) * n] = lim[4] * x[{r0} + j] - x[{c0} + j];
        o[(11 + 2 * j) * n] = x[{c0} + j] - lim[5] * x[{r0} + j];
      }}"""
    monitors = []
    for m, col in enumerate((thrust, cos_roll)):
        lines = [f"    {{ double x0 = s[{col}];", f"      out[(long)({nb + m}) * n + i] = x0 * x0;"]
        if order > 2:
            lines += [f"      double x1 = s[{width + col}];",
                      f"      out[(long)({rows + nb + m}) * n + i] = 2 * x0 * x1;"]
        if order > 3:
            lines += [f"      double x2 = s[{2 * width + col}];",
                      f"      out[(long)({2 * rows + nb + m}) * n + i] = 2 * (x1 * x1 + x0 * x2);"]
        monitors.append("\n".join(lines) + " }")
    mon = "\n".join(monitors)
    return f"""
int quadopt_rows_{order}(long i0, long i1, long n, const double* d, const double* y, const double* p,
                         const double* lim, double* out) {{
  double s4[{4 * width * levels}];
  for (long b = i0; b < i1; b += 4) {{
    /* four samples through the vectorised kernel (the one-sample kernel's doubles), the rest alone */
    long m = i1 - b < 4 ? i1 - b : 4;
    if (m == 4 ? quadopt_eval_lanes_{order}(4, d + b * {n_in}, y + b * {n_yaw}, p, s4)
               : quadopt_eval_{order}(m, d + b * {n_in}, y + b * {n_yaw}, p, s4)) return 1;
    for (long i = b; i < b + m; ++i) {{
    const double* s = s4 + (i - b) * {width * levels};
    for (int k = 0; k < {levels}; ++k) {{
      const double* x = s + k * {width};
      double* o = out + (long)k * {rows} * n + i;
      if (k == 0) {{
        o[0] = lim[0] - x[{thrust}];
        o[n] = x[{thrust}] - lim[1];
        for (int j = 0; j < 4; ++j) {{
          o[(2 + 2 * j) * n] = lim[2] - x[{m0} + j];
          o[(3 + 2 * j) * n] = x[{m0} + j] - lim[3];
        }}
      }} else {{
        o[0] = -x[{thrust}];
        o[n] = x[{thrust}];
        for (int j = 0; j < 4; ++j) {{
          o[(2 + 2 * j) * n] = -x[{m0} + j];
          o[(3 + 2 * j) * n] = x[{m0} + j];
        }}
      }}{lag}
    }}
{mon}
    }}
  }}
  return 0;
}}
"""
