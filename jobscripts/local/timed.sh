#!/bin/bash
# Runs one MPI rank under /usr/bin/time, appending "rank-cpu: U user S sys E wall" to $FB_TIME_FILE
# (jobscripts/local/run-point.sh). Without /usr/bin/time it just runs the command.
if [ -x /usr/bin/time ] && [ -n "${FB_TIME_FILE:-}" ]; then
  exec /usr/bin/time -a -o "$FB_TIME_FILE" -f "rank-cpu: %U user %S sys %e wall" "$@"
fi
exec "$@"
