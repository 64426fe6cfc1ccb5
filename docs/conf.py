"""Sphinx configuration of the sb3-prmorl documentation (MyST Markdown pages, the furo theme).

Build: ``python -m sphinx -W -n --keep-going -b html docs docs/_build/html``; the guide's examples run with
``python -m sphinx -b doctest docs docs/_build/doctest``.
"""

from __future__ import annotations

import importlib
import os
import shutil
import sys
import types
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # the doctests train tiny models; one thread is the fastest there

import sb3_prmorl

project = "sb3-prmorl"
author = "sb3-prmorl contributors"
copyright = "2026, sb3-prmorl contributors"
release = sb3_prmorl.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.doctest",
    "sphinx.ext.viewcode",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]

myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3

html_theme = "furo"
html_title = f"sb3-prmorl {release}"
html_static_path = ["_static"]

# --- API reference --------------------------------------------------------------------------------------------
autosummary_generate = True
autodoc_member_order = "bysource"
# In the signature: "description" would take a class's parameter types from its attribute annotations (SB3's
# ``env: VecEnv``), not from ``__init__``.
autodoc_typehints = "signature"
# Each name is documented once, in the module that defines it: packages re-export names in __all__, which
# autodoc would otherwise document a second time there.
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
autodoc_inherit_docstrings = False

# --- doctest --------------------------------------------------------------------------------------------------
doctest_global_setup = """
import torch
torch.set_num_threads(1)
"""

# --- nitpicky references ---------------------------------------------------------------------------------------
# There is no network here, so no intersphinx. A reference that Sphinx cannot resolve is looked up in Python
# instead (see ``_resolve``): one of ours written by its re-exported name (``sb3_prmorl.PRMORL``) or by a name the
# docstring's module or class sees is linked to where it is documented; one that names another library's object
# (numpy, torch, gymnasium, SB3, the standard library) is rendered as plain code. A name that resolves to nothing
# stays a warning, so a renamed or misspelt reference fails the build.
nitpick_ignore = [
    # An instance attribute that ``PRMORL.__init__`` sets from its parameter of that name (documented there).
    ("py:attr", "act_within_data_preferences"),
]


def _find(target: str, module_name: str | None, class_name: str | None) -> object | None:
    """The Python object a reference names: an absolute dotted path, or a name the docstring's module or class sees."""
    parts = target.lstrip("~.").split(".")
    roots: list[object] = []
    if module_name and module_name in sys.modules:
        module = sys.modules[module_name]
        owner = getattr(module, (class_name or "").split(".")[0], None) if class_name else None
        bases = owner.__mro__ if isinstance(owner, type) else ()
        roots.extend(bases)
        roots.append(module)
        # A signature inherited from a base class names what the base's module imports.
        roots.extend(sys.modules[base.__module__] for base in bases if base.__module__ in sys.modules)
    for length in range(len(parts), 0, -1):
        try:
            roots.append(importlib.import_module(".".join(parts[:length])))
        except Exception:
            continue
        found = _walk(roots[-1], parts[length:])
        if found is not None:
            return found
        roots.pop()
    for root in roots:
        found = _walk(root, parts)
        if found is not None:
            return found
    return None


def _walk(root: object, parts: list[str]) -> object | None:
    obj = root
    for part in parts:
        if isinstance(obj, type):
            obj = obj.__dict__.get(part, getattr(obj, part, None)) if hasattr(obj, part) else None
        else:
            obj = getattr(obj, part, None)
        if obj is None:
            return None
    return obj


def _canonical(obj: object) -> str | None:
    if isinstance(obj, types.ModuleType):
        return obj.__name__
    obj = getattr(obj, "__func__", obj)  # classmethods and staticmethods
    if isinstance(obj, property):
        obj = obj.fget
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    return f"{module}.{qualname}" if module and qualname else None


def _resolve(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"]
    if target.startswith("<") or "[" in target:
        # Not a name: a default value's repr (``<function <lambda>>``) in a signature, or a piece of an annotation
        # that Sphinx split badly (``dict[str`` of ``ClassVar[dict[str, Any]]``).
        return contnode
    obj = _find(target, node.get("py:module"), node.get("py:class"))
    if obj is None:
        # A short name of a class documented elsewhere (``OfflineMOAlgorithm.save`` in a module that does not import
        # it): the one documented object of that name.
        head, _, rest = target.lstrip("~.").partition(".")
        owners = [name for name in env.get_domain("py").objects if name.endswith(f".{head}")]
        if len(owners) == 1:
            obj = _find(f"{owners[0]}.{rest}" if rest else owners[0], None, None)
    if obj is None:
        return None
    canonical = _canonical(obj)
    ours = canonical is not None and canonical.split(".")[0] == "sb3_prmorl"
    if ours and canonical != target and not any(part.startswith("_") for part in canonical.split(".")):
        domain = env.get_domain("py")
        for role in ("class", "meth", "func", "attr", "data", "exc", "obj"):
            resolved = domain.resolve_xref(env, node["refdoc"], app.builder, role, canonical, node, contnode)
            if resolved is not None:
                return resolved
        return None  # ours but undocumented: a real gap, so the warning stays
    if ours:
        return contnode if any(part.startswith("_") for part in canonical.split(".")) else None
    return contnode  # another library's object, or a typing construct without a page of its own


# --- the command line's --help texts -----------------------------------------------------------------------------
def _write_cli_help(app) -> None:
    """Write ``sb3-prmorl [COMMAND] --help`` into ``_build/cli_help/`` for the CLI page, so it never goes stale."""
    import argparse

    from sb3_prmorl.cli import build_parser

    os.environ["COLUMNS"] = "100"  # argparse wraps at the terminal's width
    parser = build_parser()
    folder = Path(app.srcdir) / "_build" / "cli_help"
    folder.mkdir(parents=True, exist_ok=True)
    texts = {"sb3-prmorl": parser.format_help()}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            texts.update({f"sb3-prmorl-{name}": sub.format_help() for name, sub in action.choices.items()})
    for name, text in texts.items():
        path = folder / f"{name}.txt"
        if not path.exists() or path.read_text() != text:
            path.write_text(text)


def _clear_generated(app) -> None:
    """Remove the API stubs of earlier builds, so that a module dropped from the reference leaves no orphan page."""
    shutil.rmtree(Path(app.srcdir) / "api" / "generated", ignore_errors=True)


def setup(app):
    app.connect("missing-reference", _resolve)
    app.connect("builder-inited", _clear_generated, priority=100)  # before autosummary writes the stubs (500)
    app.connect("builder-inited", _write_cli_help)
