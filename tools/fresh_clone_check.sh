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
make demo
# (the demo writes videos/paper-fig4.mp4 once the MuJoCo demo exists)
echo "fresh clone check: OK ($work/patrolnav)"
