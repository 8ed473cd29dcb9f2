#!/usr/bin/env bash
# Builds the tick benchmark (`cargo bench --bench tick --no-run`) of the
# tree in the current directory, into the target directory cargo's
# environment names, and prints the path of its executable; prints
# nothing if it did not build. Valgrind and alternated runs need the
# executable itself, not cargo's runner.
set -eu
cargo bench --bench tick --no-run --message-format=json 2>/dev/null |
    python3 -c 'import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "tick" and m.get("executable"):
        print(m["executable"])'
