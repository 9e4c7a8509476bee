#!/usr/bin/env python3
"""Print the Debian mirror this machine's apt is configured with, for a suite's ``main``.

    debian_mirror.py [--suite bookworm] [SOURCE_FILE ...]

Reads the one-line format (``/etc/apt/sources.list``, ``sources.list.d/*.list``) and the deb822
format (``sources.list.d/*.sources``), and prints the first enabled ``deb`` source that carries
the suite with the ``main`` component and is not a security archive, as

    URI<TAB>SIGNED_BY

(SIGNED_BY empty when the source names no keyring).  A local mirror or a caching proxy configured
there is what is printed, so a line derived from it (bookworm-backports) goes the same way.  With no
such source it prints nothing and exits 1; the caller chooses the fallback.  Standard library only:
it runs before the project's virtual environment exists.
"""
from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

DEFAULT_FILES = ("/etc/apt/sources.list", "/etc/apt/sources.list.d/*.list",
                 "/etc/apt/sources.list.d/*.sources")


def _one_line_entries(text: str):
    """(types, uris, suites, components, signed_by) of each line of the one-line format."""
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        options = {}
        if "[" in line and "]" in line:
            head, rest = line.split("[", 1)
            opts, tail = rest.split("]", 1)
            line = head + tail
            for opt in opts.split():
                key, _, value = opt.partition("=")
                options[key.lower()] = value
        words = line.split()
        if len(words) < 3:
            continue
        yield [words[0]], [words[1]], [words[2]], words[3:], options.get("signed-by", "")


def _deb822_entries(text: str):
    """The same tuple for each stanza of the deb822 format (``Enabled: no`` stanzas skipped)."""
    for stanza in _stanzas(text):
        if stanza.get("enabled", "yes").lower() == "no":
            continue
        signed_by = stanza.get("signed-by", "")
        if "\n" in signed_by:  # an inline key block, not a keyring path: nothing to pass on
            signed_by = ""
        yield (stanza.get("types", "").split(), stanza.get("uris", "").split(),
               stanza.get("suites", "").split(), stanza.get("components", "").split(), signed_by)


def _stanzas(text: str):
    fields: dict[str, str] = {}
    key = None
    for raw in text.splitlines() + [""]:
        if raw.startswith("#"):
            continue
        if not raw.strip():
            if fields:
                yield fields
            fields, key = {}, None
        elif raw[0] in " \t" and key:
            fields[key] += "\n" + raw.strip()  # a continuation (an inline keyring, say)
        elif ":" in raw:
            key, _, value = raw.partition(":")
            key = key.strip().lower()
            fields[key] = value.strip()


def find_mirror(suite: str, files) -> tuple[str, str] | None:
    for pattern in files:
        for name in sorted(glob.glob(pattern)) if any(c in pattern for c in "*?[") else [pattern]:
            path = Path(name)
            if not path.is_file():
                continue
            text = path.read_text(errors="replace")
            entries = _deb822_entries(text) if path.suffix == ".sources" else _one_line_entries(text)
            for types, uris, suites, components, signed_by in entries:
                if "deb" not in types or suite not in suites or "main" not in components:
                    continue
                for uri in uris:
                    if "security" not in uri:
                        return uri.rstrip("/"), signed_by
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", default="bookworm")
    ap.add_argument("files", nargs="*", default=list(DEFAULT_FILES))
    args = ap.parse_args(argv)
    found = find_mirror(args.suite, args.files)
    if found is None:
        return 1
    print("\t".join(found))
    return 0


if __name__ == "__main__":
    sys.exit(main())
