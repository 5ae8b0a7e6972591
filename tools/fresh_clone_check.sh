#!/usr/bin/env bash
# Clone the committed HEAD into a temporary folder and run the README's
# quick-start demo command there from nothing (new .venv, install, run).
# `make test` itself is what CI runs on its own fresh clone.
set -euo pipefail
source_repo=$(git rev-parse --show-toplevel)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
git clone --quiet "$source_repo" "$work/patrolnav"
cd "$work/patrolnav"
rm -f videos/paper-fig4.mp4  # the committed example: prove the demo writes it anew
make demo
test -s videos/paper-fig4.mp4 || { echo "fresh clone: make demo wrote no videos/paper-fig4.mp4" >&2; exit 1; }
echo "fresh clone check: OK ($work/patrolnav)"
