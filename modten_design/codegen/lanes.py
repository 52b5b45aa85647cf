"""C for an SX Function evaluated on :data:`WIDTH` cases at once (SIMD lanes).

casadi's own C evaluates one case per call: a chain of scalar operations whose latency
(divisions, square roots) leaves most of a core idle.  :func:`lane_source` writes the same
operations, in the same order, on GCC vector types of :data:`WIDTH` doubles: every
arithmetic operation becomes one vector instruction for the lanes' cases (AVX2: four), and
each lane rounds exactly as the scalar code does (the same IEEE operations, no fused
multiply-adds: the library is compiled with ``-ffp-contract=off``).  Square roots and the
other transcendental functions are evaluated lane by lane with the C library's (sqrt
vectorises under ``-fno-math-errno``), so they too agree with the scalar code bit for bit;
sine and cosine, the costliest, come from glibc's vector maths library (libmvec, within 4
ulp) where it is found on an x86-64 Linux machine with AVX2 (looked up when the library
loads), else lane by lane too.

Arrays are lane-interleaved: entry j of an input (or nonzero j of an output) of the lanes'
cases is ``x[j * WIDTH + lane]``.  The generated function ``name(arg, res)`` reads
``arg[i]`` and writes ``res[i]`` where that pointer is not null.  Machinery only: the
instruction list is casadi's (``Function.instruction_id`` and friends).
"""
from __future__ import annotations

__all__ = ["WIDTH", "PRELUDE", "lane_source", "lanes_apply"]

#: Cases per vector (four doubles: one AVX2 register).
WIDTH = 4

#: Types and helpers the generated functions use (once per C source).
PRELUDE = r"""
/* ---- modten_design SIMD lanes (codegen/lanes.py) ---- */
#include <string.h>
#define MTL_W %(w)d
typedef double mtlv __attribute__((vector_size(8 * MTL_W)));
typedef long long mtlm __attribute__((vector_size(8 * MTL_W)));
static inline mtlv mtl_load(const double* a) { mtlv r; memcpy(&r, a, sizeof r); return r; }
static inline void mtl_store(double* a, mtlv v) { memcpy(a, &v, sizeof v); }
static inline mtlv mtl_set(double c) { mtlv r = {0}; return r + c; }
static inline mtlv mtl_bool(mtlm m) { return __builtin_convertvector(-m, mtlv); }
static inline mtlv mtl_keep(mtlv x, mtlm m) { return (mtlv) ((mtlm) x & m); }
#define MTL_LANEWISE1(name, expr) \
  static inline mtlv name(mtlv a) { mtlv r; int l; \
    for (l = 0; l < MTL_W; ++l) { double x = a[l]; r[l] = (expr); } return r; }
#define MTL_LANEWISE2(name, expr) \
  static inline mtlv name(mtlv a, mtlv b) { mtlv r; int l; \
    for (l = 0; l < MTL_W; ++l) { double x = a[l], y = b[l]; r[l] = (expr); } return r; }
MTL_LANEWISE1(mtl_sqrt, sqrt(x))
MTL_LANEWISE1(mtl_sin_l, sin(x))
MTL_LANEWISE1(mtl_cos_l, cos(x))
#if MTL_W == 4 && defined(__x86_64__) && defined(__AVX2__) && defined(__linux__)
/* glibc's vector sine and cosine (libmvec, AVX2: 4 lanes a call, within 4 ulp), looked up
   when the library loads; without them, the C library's lane by lane */
#include <dlfcn.h>
#define MTL_VMATH 1
typedef mtlv (*mtl_vfn)(mtlv);
static mtl_vfn mtl_vsin, mtl_vcos;
__attribute__((constructor)) static void mtl_vload(void) {
  void* h = dlopen("libmvec.so.1", RTLD_NOW | RTLD_LOCAL);
  if (h) {
    mtl_vsin = (mtl_vfn) dlsym(h, "_ZGVdN4v_sin");
    mtl_vcos = (mtl_vfn) dlsym(h, "_ZGVdN4v_cos");
  }
  if (!mtl_vsin || !mtl_vcos) mtl_vsin = mtl_vcos = 0;
}
#endif
#ifdef MTL_VMATH
#define MTL_VECTOR_OR_LANEWISE(name, vfn, lfn) \
  static inline mtlv name(mtlv a) { return vfn ? vfn(a) : lfn(a); }
#else
#define MTL_VECTOR_OR_LANEWISE(name, vfn, lfn) \
  static inline mtlv name(mtlv a) { return lfn(a); }
#endif
MTL_VECTOR_OR_LANEWISE(mtl_sin, mtl_vsin, mtl_sin_l)
MTL_VECTOR_OR_LANEWISE(mtl_cos, mtl_vcos, mtl_cos_l)
"""

#: casadi operations evaluated lane by lane with the C library's function of one or two
#: arguments (each declared once in :data:`PRELUDE` as ``mtl_<function>``)
_LANEWISE1 = {"TAN": "tan", "EXP": "exp", "LOG": "log", "FABS": "fabs", "ASIN": "asin",
              "ACOS": "acos", "ATAN": "atan", "SINH": "sinh", "COSH": "cosh", "TANH": "tanh",
              "FLOOR": "floor", "CEIL": "ceil"}
_LANEWISE2 = {"ATAN2": "atan2", "POW": "pow", "CONSTPOW": "pow", "FMIN": "fmin",
              "FMAX": "fmax", "COPYSIGN": "copysign"}
PRELUDE += "".join(f"MTL_LANEWISE1(mtl_{f}, {f}(x))\n" for f in _LANEWISE1.values())
PRELUDE += "MTL_LANEWISE1(mtl_sign, x < 0 ? -1. : x > 0 ? 1. : x)\n"
PRELUDE += "".join(f"MTL_LANEWISE2(mtl_{f}, {f}(x, y))\n"
                   for f in dict.fromkeys(_LANEWISE2.values()))


def _templates():
    """casadi operation code -> C expression over the work names (a, b: inputs)."""
    import casadi as ca
    t = {"ASSIGN": "{a}", "ADD": "{a} + {b}", "SUB": "{a} - {b}", "MUL": "{a} * {b}",
         "DIV": "{a} / {b}", "NEG": "-{a}", "SQ": "{a} * {a}", "TWICE": "{a} + {a}",
         "INV": "1.0 / {a}", "SQRT": "mtl_sqrt({a})", "SIN": "mtl_sin({a})",
         "COS": "mtl_cos({a})", "SIGN": "mtl_sign({a})",
         "LT": "mtl_bool({a} < {b})", "LE": "mtl_bool({a} <= {b})",
         "EQ": "mtl_bool({a} == {b})", "NE": "mtl_bool({a} != {b})",
         "NOT": "mtl_bool({a} == 0.0)",
         "AND": "mtl_bool(({a} != 0.0) & ({b} != 0.0))",
         "OR": "mtl_bool(({a} != 0.0) | ({b} != 0.0))",
         "IF_ELSE_ZERO": "mtl_keep({b}, {a} != 0.0)"}
    t.update({op: f"mtl_{f}({{a}})" for op, f in _LANEWISE1.items()})
    t.update({op: f"mtl_{f}({{a}}, {{b}})" for op, f in _LANEWISE2.items()})
    return {getattr(ca, "OP_" + k): v for k, v in t.items() if hasattr(ca, "OP_" + k)}


def _constant(c: float) -> str:
    import math
    if math.isnan(c):
        return "mtl_set(NAN)"
    if math.isinf(c):
        return f"mtl_set({'-' if c < 0 else ''}INFINITY)"
    return f"mtl_set({c!r})"


def lanes_apply(fn) -> bool:
    """Whether :func:`lane_source` can write ``fn``: an SX Function of known operations."""
    if not fn.is_a("SXFunction"):
        return False
    import casadi as ca
    known = _templates()
    special = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST}
    return all(fn.instruction_id(k) in known or fn.instruction_id(k) in special
               for k in range(fn.n_instructions()))


def lane_source(fn, name: str) -> str:
    """C function ``static void name(const double* const* arg, double* const* res)``
    evaluating the SX Function ``fn`` on :data:`WIDTH` lane-interleaved cases (needs
    :data:`PRELUDE` before it).  Raises ValueError for an operation it does not know
    (:func:`lanes_apply`)."""
    import casadi as ca
    if not fn.is_a("SXFunction"):
        raise ValueError(f"{fn.name()} is not an SX Function")
    known = _templates()
    body = []
    W = WIDTH
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        if op == ca.OP_INPUT:
            i, j = fn.instruction_input(k)
            body.append(f"  w{fn.instruction_output(k)[0]} = mtl_load(arg[{i}] + {j * W});")
        elif op == ca.OP_OUTPUT:
            i, j = fn.instruction_output(k)
            body.append(f"  if (res[{i}]) mtl_store(res[{i}] + {j * W}, "
                        f"w{fn.instruction_input(k)[0]});")
        elif op == ca.OP_CONST:
            body.append(f"  w{fn.instruction_output(k)[0]} = "
                        f"{_constant(float(fn.instruction_constant(k)))};")
        elif op in known:
            ins = fn.instruction_input(k)
            a = f"w{ins[0]}"
            b = f"w{ins[1]}" if len(ins) > 1 else ""
            body.append(f"  w{fn.instruction_output(k)[0]} = "
                        f"{known[op].format(a=a, b=b)};")
        else:
            raise ValueError(f"{fn.name()}: operation {op} has no lane form")
    n = max(fn.sz_w(), 1)
    decl = ["  mtlv " + ", ".join(f"w{i}" for i in range(s, min(n, s + 16))) + ";"
            for s in range(0, n, 16)]
    return (f"static void {name}(const double* const* arg, double* const* res) {{\n"
            + "\n".join(decl + body) + "\n}\n")
