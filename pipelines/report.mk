# One report for the whole toolkit (issue 14): `make bench-report` measures every method of
# bench/report/run.py's METHODS table (dense cube:R, SH order L, Haar K, CPCA K×R, bounces N,
# DTIT K) against the Mitsuba references in assets/refs: precompute time (wall and CPU, per
# stage), stored bytes, relight ms/frame, relative RMSE in the mask, and the time mc-render needs
# for the same error (an spp ladder, interpolated log-log). Writes bench/REPORT.md, the SVG plots
# bench/report/*.svg and bench/results/report.csv; stage outputs under bench/results/tmp/report/.
# Each stage is skipped when its output exists (FORCE=1 reruns them all), so a crash near the end
# is cheap. The default (128² images) takes ~15 min on 2 cores; BIG=1 renders at the references'
# 256² (its own stage directory).
#
# Knobs: BIG, FORCE, REPORT_ONLY (regular expression over method names),
# REPORT_LADDER (mc-render spp), REPORT_FRAMES, REPORT_NOTE (a line under the machine in
# REPORT.md), and THREADS, BIN from the Makefile.

BIG ?=
FORCE ?=
REPORT_ONLY ?= .*
REPORT_LADDER ?= 1 4 16 64 256 1024
REPORT_FRAMES ?= 16
REPORT_NOTE ?=

# The Makefile's bench-report runs this (after `tools`).
REPORT_RUN = BIG=$(BIG) FORCE=$(FORCE) ONLY='$(REPORT_ONLY)' LADDER='$(REPORT_LADDER)' \
	  FRAMES=$(REPORT_FRAMES) REPORT_NOTE='$(REPORT_NOTE)' THREADS=$(THREADS) BIN=$(BIN) \
	  MAPS_DIR=$(MAPS_DIR) python3 bench/report/run.py
