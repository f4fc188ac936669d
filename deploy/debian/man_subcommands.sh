#!/usr/bin/env bash
# Writes a help2man include file with every subcommand's --help, so that the man page lists
# each subcommand's options exactly as the binary does. Usage: man_subcommands.sh BINARY OUT
set -euo pipefail
bin=$1 out=$2
{
  echo "[SUBCOMMANDS]"
  for sub in plan evaluate coordinator worker calibrate generate; do
    echo ".SS \"sprayplan $sub\""
    echo ".nf"
    # roff: backslashes escaped, a leading dot or quote neutralised.
    "$bin" "$sub" --help | sed -e 's/\\/\\e/g' -e "s/^\([.']\)/\\\\\&\1/"
    echo ".fi"
  done
} >"$out"
