# Shared helpers of the fluidbed jobscripts (sourced by submit.sh and the tests; docs/jobscripts.md).
# Plain bash + awk, no other tools: they must work on a login node as it comes.

# fb_yaml_get FILE SECTION KEY [DEFAULT]: the value of SECTION: {KEY: v} in a fluidbed case file (block or flow
# style, one level, comments stripped), or DEFAULT when absent.
fb_yaml_get() {
  local v
  v=$(awk -v s="$2" -v k="$3" '
    /^[^ \t#][^:]*:/ {
      sec = $0; sub(/:.*/, "", sec); rest = $0; sub(/^[^:]*:[ \t]*/, "", rest); sub(/[ \t]*#.*/, "", rest)
      if (sec == s && rest ~ /^\{/) {
        gsub(/[{}]/, "", rest); n = split(rest, a, ",")
        for (i = 1; i <= n; i++) { split(a[i], kv, ":"); kk = kv[1]; gsub(/[ \t]/, "", kk)
          if (kk == k) { vv = kv[2]; gsub(/[ \t]/, "", vv); print vv; exit } }
      }
      next
    }
    sec == s && $0 ~ ("^[ \t]+" k ":") { vv = $0; sub(/^[^:]*:[ \t]*/, "", vv); sub(/[ \t]*#.*/, "", vv); gsub(/[ \t]/, "", vv); print vv; exit }
  ' "$1")
  if [ -n "$v" ]; then echo "$v"; else echo "${4:-}"; fi
}

# fb_hms SECONDS -> H:MM:SS ; fb_seconds H:MM:SS (or MM:SS, or S) -> seconds
fb_hms() { awk -v s="$1" 'BEGIN { s = int(s + 0.5); printf "%d:%02d:%02d\n", s / 3600, (s / 60) % 60, s % 60 }'; }
fb_seconds() { awk -v t="$1" 'BEGIN { n = split(t, a, ":"); s = 0; for (i = 1; i <= n; i++) s = s * 60 + a[i]; print s }'; }

# fb_dem_dt CASE: the DEM step fluidbed takes for a case (contact time / dem_steps_per_collision, divided into the
# flow step when the gas is on): t_c = sqrt(m_eff (pi^2 + ln^2 e_n) / k_n), m_eff = m/2 (docs/dem.md).
fb_dem_dt() {
  local c=$1
  awk -v d="$(fb_yaml_get "$c" dem diameter 0.5e-3)" -v rho="$(fb_yaml_get "$c" dem density 925)" \
      -v kn="$(fb_yaml_get "$c" dem kn 200)" -v en="$(fb_yaml_get "$c" dem e_n 0.8)" \
      -v spc="$(fb_yaml_get "$c" dem steps_per_collision 20)" -v gas="$(fb_yaml_get "$c" gas enabled false)" \
      -v flow="$(fb_yaml_get "$c" gas flow_step 1.0e-4)" 'BEGIN {
    pi = 3.141592653589793; m = rho * pi * d * d * d / 6; L = log(en)
    tc = sqrt(0.5 * m * (pi * pi + L * L) / kn); dt = tc / spc
    if (gas == "true") { n = int(flow / dt); if (n * dt < flow * (1 - 1e-12)) n++; dt = flow / n }
    printf "%.6e\n", dt }'
}

# fb_estimate_seconds CASE RANKS THROUGHPUT_PER_CORE EFFICIENCY [RUN_TIME] [COUNT]: wall seconds for the whole run
# = bed_count x run_time / dem_dt particle-steps at THROUGHPUT_PER_CORE x RANKS x EFFICIENCY, plus 20 % and the
# set-up (2 min).
fb_estimate_seconds() {
  local c=$1 ranks=$2 tpc=$3 eff=$4
  local T=${5:-$(fb_yaml_get "$c" run time 0.1)} N=${6:-$(fb_yaml_get "$c" bed count 0)}
  awk -v N="$N" -v T="$T" -v dt="$(fb_dem_dt "$c")" -v p="$ranks" -v tpc="$tpc" -v eff="$eff" 'BEGIN {
    printf "%.0f\n", 1.2 * N * T / dt / (tpc * p * eff) + 120 }'
}

# fb_factor2 F: "fx fy" with fx * fy = F, fx >= fy, as square as possible (weak scaling cross-sections)
fb_factor2() {
  local f=$1 y
  for ((y = 1; y * y <= f; y++)); do :; done
  for ((y = y - 1; y >= 1; y--)); do
    if ((f % y == 0)); then echo "$((f / y)) $y"; return; fi
  done
}
