"""The compiler's own temporary files go to the building process's private folder (removed on every exit path,
an interrupt's included: :mod:`flexflock_base.tempdirs`), not to the shared temporary folder, where a killed
gcc leaves its ``cc*.s`` and ``cc*.o``."""
from __future__ import annotations

import os

from flexflock_base.tempdirs import private_folder
from flexflock_ref.native import build

#: a stand-in for gcc that writes the TMPDIR it was given into its output (``-o PATH``)
_FAKE_COMPILER = """#!/bin/sh
while [ "$#" -gt 0 ]; do
  if [ "$1" = "-o" ]; then printf '%s' "$TMPDIR" > "$2"; fi
  shift
done
"""


def test_gcc_temporaries_go_to_the_private_folder(tmp_path, monkeypatch):
    fake = tmp_path / "gcc"
    fake.write_text(_FAKE_COMPILER)
    fake.chmod(0o755)
    monkeypatch.setattr(build, "COMPILER", str(fake))
    out = tmp_path / "lib.so"
    build.compile_library("int f(void) { return 0; }", out, ("-O1",))
    assert out.read_text() == private_folder("lib")
    assert os.environ.get("TMPDIR") != private_folder("lib")  # only the compiler's environment changed
