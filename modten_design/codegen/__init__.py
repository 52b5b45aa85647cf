"""Machinery to evaluate the physics fast: casadi Functions through numpy buffers or as
compiled C, and the on-disk cache of compiled libraries.  Imports no physics.

The names below are loaded on first use (``codegen.auto``, ``codegen.compile_library``):
importing the package loads neither casadi nor numpy.
"""

__all__ = ["AutoCompiler", "Evaluators", "evaluators", "auto", "BufferedFunction",
           "CompiledFunction", "CompilerNotFoundError", "c_source", "compile_library",
           "default_codegen_dir", "cached_function"]

#: public name -> the module of this package that defines it
_HOME = {"auto": None, "AutoCompiler": "auto", "Evaluators": "auto", "evaluators": "auto",
         "CompilerNotFoundError": "compiler", "c_source": "compiler",
         "compile_library": "compiler", "default_codegen_dir": "compiler",
         "cached_function": "fncache", "BufferedFunction": "functions",
         "CompiledFunction": "functions"}


def __getattr__(name):
    import importlib
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    home = _HOME[name]
    if home is None:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
