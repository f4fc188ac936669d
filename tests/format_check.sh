#!/usr/bin/env bash
# The files kept formatted by .clang-format (clang-format 14, Debian 12): every file added since
# the configuration was; add yours here. The older files are hand-formatted in the same style
# and are not reformatted in one sweep (it would break the merge of every open branch).
set -euo pipefail
cd "$(dirname "$0")/.."
files=(
  core/include/sprayplan/colour_scale.h core/include/sprayplan/image.h core/include/sprayplan/subdivision.h
  core/include/sprayplan/surface_render.h core/include/sprayplan/report_html.h
  core/src/colour_scale.cpp core/src/image.cpp core/src/subdivision.cpp core/src/surface_render.cpp
  core/src/report_html.cpp coordinator/progress.h coordinator/progress.cpp
  tests/test_subdivision.cpp tests/test_image.cpp tests/test_colour_scale.cpp tests/test_surface_render.cpp
  tests/test_report_html.cpp tests/test_progress.cpp tests/test_output_contract.cpp
  cyclone/cyclone_client.cpp tests/test_cyclone_client.cpp deploy/examples/cyclone_plant.c
  idl/dds_security.h idl/dds_security.cpp tests/test_security.cpp tests/dds_forger.cpp
)
clang-format --dry-run -Werror "${files[@]}"
echo "format_check: ${#files[@]} files formatted"
