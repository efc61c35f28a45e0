#!/bin/bash
# Scaling table (CSV, Markdown) and chart (PNG) from fluidbed runs: jobscripts/collect.sh DIR [--out PREFIX]
# (DIR: a study's directory from jobscripts/submit.sh, one sub-directory per point with the summary.json its run
# left; or summary files). See jobscripts/collect.py and docs/jobscripts.md.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
py=python3
[ -x /usr/bin/python3 ] && py=/usr/bin/python3 # the system python has matplotlib on Debian (python3-matplotlib)
exec "$py" "$here/collect.py" "$@"
