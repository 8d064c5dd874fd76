"""Finding and reading grammar files: the file-system edge of the (pure) grammar engine."""

from __future__ import annotations

from pathlib import Path

from .grammar import Grammar, GrammarError, GrammarIssue, parse_grammar_text
from .plugins import PluginManager, get_plugin_manager

DEFAULT_GRAMMAR = "default"


def load_grammar(path: str | Path) -> Grammar:
    """Read and validate a grammar file; raises :class:`GrammarError` listing every problem."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise GrammarError([GrammarIssue(str(p), "(file)",
                                         f"cannot read: {exc.strerror or exc}")]) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise GrammarError([GrammarIssue(str(p), "(file)", "not UTF-8 text")]) from None
    return parse_grammar_text(text, str(p))


def resolve_grammar(name_or_path: str | None = None, pm: PluginManager | None = None) -> Grammar:
    """``--grammar`` accepts a file path or the name of a grammar a plugin ships."""
    target = name_or_path or DEFAULT_GRAMMAR
    p = Path(target)
    if p.suffix == ".toml" or p.exists() or "/" in target:
        return load_grammar(p)
    pm = pm or get_plugin_manager()
    shipped = pm.grammars()
    if target not in shipped:
        known = ", ".join(sorted(shipped)) or "none"
        raise GrammarError([GrammarIssue(target, "(name)", f"no such grammar file, and no "
                                         f"installed grammar of that name (installed: {known})")])
    return load_grammar(shipped[target].path)
