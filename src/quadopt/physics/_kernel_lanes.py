"""The compiled kernels over four cells (or samples) at once: the same generated code on vectors.

CasADi's C generator writes the interval evaluator and the point evaluator as straight-line code,
one operation per statement on scalar temporaries (``a0012=(a0011*a0012);``), one cell or sample
per call. Here every statement is rewritten, one by one, onto GCC/Clang vector types holding four
cells' values: each ``+ - * /`` becomes the same IEEE operation in each lane (correctly rounded, as
the scalar one), ``fabs`` a mask of the sign bit, a comparison a lane mask turned into 1.0 or 0.0,
``(c ? x : 0)`` a mask of x's bits, and ``sqrt``, ``sin``, ``cos``, ``fmax`` the C library's, lane
by lane. No statement is reordered and nothing is fused (both kernels' files keep
``-ffp-contract=off``), so each lane computes exactly the scalar kernel's doubles: each library's
known answer compares the two bit for bit (:func:`quadopt.physics._kernel._known_answer`,
``_interval_known_answer``), and a statement this rewriting does not know is an error at
generation time, never a silent change. On the reference machine an interval cell costs 0.61 us
instead of 3.6 us and a point sample 0.09 us instead of 0.23 us (``-march=native``).
"""

from __future__ import annotations

import re

#: Cells per vector (AVX2's 256 bits of doubles; narrower machines split each vector in halves).
LANES = 4

_A = r"(a\d+)"
_NUM = r"([-+]?[0-9.]+(?:e[-+]?\d+)?)"


def _rules(stride: dict[int, int], n_out: int) -> list:
    lanes = range(LANES)
    return [
        (rf"^{_A}=arg\[(\d)\]\? arg\[\d\]\[(\d+)\] : 0;$",
         lambda v, i, k: f"{v}=(qv){{" + ", ".join(f"arg[{i}][{lane * stride[int(i)]}+{k}]"
                                                   for lane in lanes) + "};"),
        (rf"^{_A}={_NUM};$", lambda v, c: f"{v}=QZ+{c};"),
        (rf"^{_A}=casadi_nan;$", lambda v: f"{v}=QZ+casadi_nan;"),
        (rf"^{_A}=\({_A}([-+*/]){_A}\);$", lambda v, x, op, y: f"{v}=({x}{op}{y});"),
        (rf"^{_A}=\({_NUM}([-+*/]){_A}\);$", lambda v, c, op, x: f"{v}=((QZ+{c}){op}{x});"),
        (rf"^{_A}=\(-{_A}\);$", lambda v, x: f"{v}=(-{x});"),
        (rf"^{_A}=casadi_fabs\({_A}\);$", lambda v, x: f"{v}=qabs({x});"),
        (rf"^{_A}=casadi_sq\({_A}\);$", lambda v, x: f"{v}=({x}*{x});"),
        (rf"^{_A}=(sqrt|sin|cos)\({_A}\);$", lambda v, f, x: f"{v}=q{f}({x});"),
        (rf"^{_A}=\({_A}(<=|<|==|!=){_A}\);$", lambda v, x, op, y: f"{v}=qb({x}{op}{y});"),
        (rf"^{_A}=\(!{_A}\);$", lambda v, x: f"{v}=qb({x}==QZ);"),
        (rf"^{_A}=casadi_fmax\({_A},{_A}\);$", lambda v, x, y: f"{v}=qfmax({x},{y});"),
        (rf"^{_A}=\({_A}\?{_A}:0\);$", lambda v, c, x: f"{v}=(qv)((qm){x}&({c}!=QZ));"),
        (rf"^if \(res\[0\]!=0\) res\[0\]\[(\d+)\]={_A};$",
         lambda k, v: " ".join(f"res[0][{lane * n_out}+{k}]={v}[{lane}];" for lane in lanes)),
    ]


def lanes_header() -> str:
    """The vector type and its helpers, once per C file (before any :func:`lanes_source`)."""
    return f"""
#include <math.h>
typedef double qv __attribute__((vector_size({8 * LANES})));
typedef long long qm __attribute__((vector_size({8 * LANES})));
#define QZ ((qv){{0}})
static inline qv qabs(qv x) {{ return (qv)((qm)x & ((qm){{0}} + 0x7fffffffffffffffLL)); }}
static inline qv qb(qm c) {{ return (qv)(c & (qm)(QZ + 1.0)); }}
static inline qv qsqrt(qv x) {{ qv r; for (int l = 0; l < {LANES}; ++l) r[l] = sqrt(x[l]); return r; }}
static inline qv qsin(qv x) {{ qv r; for (int l = 0; l < {LANES}; ++l) r[l] = sin(x[l]); return r; }}
static inline qv qcos(qv x) {{ qv r; for (int l = 0; l < {LANES}; ++l) r[l] = cos(x[l]); return r; }}
static inline qv qfmax(qv x, qv y) {{
  qv r; for (int l = 0; l < {LANES}; ++l) r[l] = fmax(x[l], y[l]); return r; }}
"""


def lanes_source(src: str, function: str, n_arg: tuple[int, int], n_res: int, wrapper: str,
                 scalar: str, name: str | None = None) -> str:
    """C of ``<wrapper>(n, d, y, p, out)``: the generated ``function`` (CasADi's ``casadi_f0`` of
    ``src``, its first definition there) on ``LANES`` cells per call, with inputs of ``n_arg``
    doubles per cell in ``d`` and ``y`` (``p`` shared), ``n_res`` outputs per cell; the last
    ``n % LANES`` cells go to ``scalar`` (the one-cell wrapper of the same signature, declared
    here). ``name``: the vector function's own name (unique per file). Needs
    :func:`lanes_header` once before it. Raises ValueError on a statement it does not know."""
    start = src.index(f"static int {function}(")
    body_start = src.index("{", start) + 1
    end = src.index("\n  return 0;\n}", body_start)
    rules = [(re.compile(rx), fn) for rx, fn in _rules({0: n_arg[0], 1: n_arg[1], 2: 0}, n_res)]
    out = []
    for line in src[body_start:end].split("\n"):
        st = line.strip()
        if not st:
            continue
        if st.startswith("casadi_real "):
            out.append("  qv " + st[len("casadi_real "):])
            continue
        for rx, fn in rules:
            mo = rx.match(st)
            if mo:
                out.append("  " + fn(*mo.groups()))
                break
        else:
            raise ValueError(f"quadopt: the generated kernel's statement {st!r} has no vector form")
    a, b = n_arg
    fn_name = name or f"{function}_lanes"
    return f"""
int {scalar}(long n, const double* d, const double* y, const double* p, double* out);
static int {fn_name}(const casadi_real** arg, casadi_real** res) {{
{chr(10).join(out)}
  return 0;
}}
int {wrapper}(long n, const double* d, const double* y, const double* p, double* out) {{
  const casadi_real* arg[3];
  casadi_real* res[1];
  long i = 0;
  for (; i + {LANES} <= n; i += {LANES}) {{
    arg[0] = d + i * {a}; arg[1] = y + i * {b}; arg[2] = p;
    res[0] = out + i * {n_res};
    if ({fn_name}(arg, res)) return 1;
  }}
  return i < n ? {scalar}(n - i, d + i * {a}, y + i * {b}, p, out + i * {n_res}) : 0;
}}
"""
