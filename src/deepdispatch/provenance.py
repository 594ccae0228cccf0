"""What Snakemake records of a job, kept independent of where the run lives.

Snakemake reruns a job whose recorded set of input files or params differs from the
current one. A path of the checkout written absolutely into them (``/home/a/deepdispatch/
resources/...``) makes every copy or move of a finished run look changed, and it reruns
the whole study. :func:`workflow_path` names the workflow's own files (the shipped inputs
under ``resources/``) relative to the working directory when the run is in the checkout,
which is what the README's command does.

Snakemake also reruns a job whose script changed, but not one whose script calls library
code that changed. :func:`code_fingerprint` is a digest of the ``deepdispatch`` modules
that a script imports, directly or through other modules (every ``import`` anywhere in
them, so a module imported inside a function counts too), and each rule passes it to its
script as the param ``code``: a change to one of those modules changes the param, and
Snakemake reruns the rule's jobs and what depends on them, and no other rule. What counts
as a change is the code: each module's syntax tree without its docstrings, so a change to
comments, docstrings or formatting alone reruns nothing. The report's page templates are
code too: a module that names a template (a string constant ending in ``.j2``, a file of
the ``templates/`` folder beside the module) adds the template's text to the digest, with
the templates it includes, imports or extends, so that a change of a page's wording
reruns the rule that writes the page. Data files of the package (the JSON Schemas under
``schemas/``) validate inputs and are not part of it.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["workflow_path", "code_fingerprint", "code_param", "imported_modules"]

PACKAGE = "deepdispatch"
PACKAGE_DIR = Path(__file__).resolve().parent
TEMPLATE_SUFFIX = ".j2"
_TEMPLATE_REFS = re.compile(r"""{%-?\s*(?:include|import|extends|from)\s+["']([^"']+)["']""")


def workflow_path(basedir: str | os.PathLike, *parts: str,
                  cwd: str | os.PathLike | None = None) -> Path:
    """The path of ``basedir/parts...`` as a workflow should name it in inputs and params.

    Relative (``parts`` joined) when the working directory ``cwd`` (default: the
    process's) is ``basedir`` itself, so that the name survives copying or moving the
    checkout with its results; absolute otherwise (a run with ``--directory`` elsewhere,
    whose working directory may then move while the checkout stays).

    Parameters
    ----------
    basedir : str or os.PathLike
        The checkout (the workflow's base directory).
    *parts : str
        The path's parts under it.
    cwd : str or os.PathLike, optional
        The working directory (default: the process's).

    Returns
    -------
    Path
        The path, relative or absolute.
    """
    base = Path(basedir).resolve()
    here = Path(cwd if cwd is not None else os.getcwd()).resolve()
    return Path(*parts) if here == base else base.joinpath(*parts)


def _module_file(name: str, package_dir: Path) -> Path | None:
    """The source file of module ``name`` (``deepdispatch.x.y``) under ``package_dir``."""
    parts = name.split(".")
    if parts[0] != PACKAGE:
        return None
    base = package_dir.joinpath(*parts[1:])
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imports(tree: ast.AST, name: str, is_package: bool) -> set[str]:
    """Names of the modules (and of the names in ``from M import a``, M.a) that ``tree``,
    the module ``name``, imports; relative imports resolved."""
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = name.split(".") if is_package else name.split(".")[:-1]
                anchor = anchor[:len(anchor) - (node.level - 1)]
                module = ".".join(anchor + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
    return found


def imported_modules(script: str | os.PathLike,
                     package_dir: str | os.PathLike = PACKAGE_DIR) -> dict[str, Path]:
    """The ``deepdispatch`` modules that ``script`` imports, directly or transitively, with
    their package ``__init__`` modules.

    Parameters
    ----------
    script : str or os.PathLike
        The script.
    package_dir : str or os.PathLike, default PACKAGE_DIR
        The ``deepdispatch`` package's folder.

    Returns
    -------
    dict[str, Path]
        {module name: source file}, sorted by name.
    """
    package_dir = Path(package_dir)
    todo = list(_imports(ast.parse(Path(script).read_text()), "__main__", False))
    seen: dict[str, Path] = {}
    while todo:
        name = todo.pop()
        parts = name.split(".")
        for k in range(1, len(parts) + 1):  # importing a.b.c runs a, a.b and a.b.c
            mod = ".".join(parts[:k])
            if mod in seen:
                continue
            path = _module_file(mod, package_dir)
            if path is None:
                continue
            seen[mod] = path
            todo.extend(_module_facts(path, mod)[0])
    return dict(sorted(seen.items()))


def _strip_docstrings(tree: ast.AST) -> ast.AST:
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                node.body = body[1:] or [ast.Pass()]
    return tree


def _module_facts(path: Path, name: str) -> tuple[frozenset[str], str, frozenset[str]]:
    """(what module ``name`` at ``path`` imports, the digest of its code, the templates it
    names), parsed once per text of the file in a process."""
    return _parse_module(path.read_text(), name, path.name == "__init__.py")


@functools.cache
def _parse_module(text: str, name: str,
                  is_package: bool) -> tuple[frozenset[str], str, frozenset[str]]:
    tree = ast.parse(text)
    imports = frozenset(_imports(tree, name, is_package))
    templates = frozenset(
        node.value for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and isinstance(node.value, str)
        and node.value.endswith(TEMPLATE_SUFFIX) and "/" not in node.value
        and " " not in node.value)
    code = ast.dump(_strip_docstrings(tree), include_attributes=False)
    return imports, hashlib.sha256(code.encode()).hexdigest(), templates


def _template_texts(folder: Path, names: frozenset[str]) -> dict[str, str]:
    """{name: text} of the templates ``names`` of ``folder`` and those they include, import
    or extend; a name with no file is left out (a string that only looks like one)."""
    out: dict[str, str] = {}
    todo = sorted(names)
    while todo:
        name = todo.pop()
        path = folder / name
        if name in out or not path.is_file():
            continue
        out[name] = path.read_text()
        todo.extend(_TEMPLATE_REFS.findall(out[name]))
    return dict(sorted(out.items()))


def code_fingerprint(script: str | os.PathLike,
                     package_dir: str | os.PathLike = PACKAGE_DIR) -> str:
    """Digest (16 hex digits) of the code of every ``deepdispatch`` module ``script``
    imports (:func:`imported_modules`), comments, docstrings and formatting left out, and
    of the text of every template those modules render.

    Parameters
    ----------
    script : str or os.PathLike
        The script.
    package_dir : str or os.PathLike, default PACKAGE_DIR
        The ``deepdispatch`` package's folder.

    Returns
    -------
    str
        16 hex digits.
    """
    h = hashlib.sha256()
    for name, path in imported_modules(script, package_dir).items():
        _, digest, templates = _module_facts(path, name)
        h.update(f"{name}:{digest}\n".encode())
        for template, text in _template_texts(path.parent / "templates", templates).items():
            h.update(f"{name}:{template}:{hashlib.sha256(text.encode()).hexdigest()}\n".encode())
    return h.hexdigest()[:16]


def code_param(script: str | os.PathLike) -> Callable[[Any], str]:
    """The ``code`` param of a rule that runs ``script``: a function of the job's
    wildcards returning :func:`code_fingerprint` of the script, computed when Snakemake
    first evaluates one of the rule's jobs and kept for its other jobs (one DAG build).

    Parameters
    ----------
    script : str or os.PathLike
        The script the rule runs.

    Returns
    -------
    Callable[[Any], str]
        The param's function.
    """
    digest = functools.cache(functools.partial(code_fingerprint, Path(script)))
    return lambda wildcards: digest()
