#!/usr/bin/env bash
# Build the documentation with warnings as errors, run every tutorial, check the pages.
#
#   bash docs/build.sh            # -> docs/_build/html/index.html
#
# Needs the project installed with the docs extra (it brings train and sweep: the
# tutorials train a policy and start a local Ray head node):
#   pip install -e ".[docs]"
set -euo pipefail
cd "$(dirname "$0")"

export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}" OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
export MPLBACKEND=Agg
PYTHON="${PYTHON:-python}"

# -W: every warning is an error (a broken cross-reference, a docstring that does not
# parse, a tutorial that raises); --keep-going reports them all before failing.
# -E: read every source again (the generated pages follow the code).
rm -rf api/generated api/modules   # stubs of modules that may be gone
start=$(date +%s)
"$PYTHON" -m sphinx -W --keep-going -E -b html . _build/html
echo "docs built in $(( $(date +%s) - start )) s"

# The env pages' tables and frames; with a headless Chromium here, screenshots of them too.
if command -v chromium > /dev/null 2>&1; then
  "$PYTHON" check_html.py _build/html --screenshots _build/screenshots
else
  "$PYTHON" check_html.py _build/html
fi
