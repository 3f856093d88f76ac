"""Global options may come before or after the command (CONTRACT section 3).

Typer only knows them before the command, so they are moved to the front first.
"""

from __future__ import annotations

GLOBAL_VALUE_OPTIONS = ("--kb", "--endpoint", "--update-endpoint", "--seed")
GLOBAL_FLAGS = ("--json", "--gui")


def normalize_global_options(argv: list[str]) -> list[str]:
    """Return ``argv`` with every global option moved before the first command word.

    Tokens after a literal ``--`` are left alone. ``--opt=value`` forms are kept whole.
    """
    front: list[str] = []
    rest: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok == "--":
            rest.extend(argv[i:])
            break
        name = tok.split("=", 1)[0]
        if name in GLOBAL_FLAGS and "=" not in tok:
            front.append(tok)
        elif name in GLOBAL_VALUE_OPTIONS:
            if "=" in tok:
                front.append(tok)
            elif i + 1 < len(argv):
                front.extend([tok, argv[i + 1]])
                i += 1
            else:
                front.append(tok)  # typer reports the missing value
        else:
            rest.append(tok)
        i += 1
    return front + rest
