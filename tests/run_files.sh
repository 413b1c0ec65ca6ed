# shellcheck shell=bash
# Helpers of the shell-level tests (sourced) that read run files: CSV files by
# column name (their header line), never by column number. JSON files are read
# with jq directly.
#   csv_col FILE NAME     prints the 1-based index of column NAME in FILE's
#                         header; no such column (or no file): a message on
#                         stderr and status 2
#   csv_awk FILE NAME... -- [AWK OPTIONS...] PROGRAM
#                         runs awk -F, PROGRAM on FILE with each NAME an awk
#                         variable holding that column's index, so PROGRAM reads
#                         $verified_success, $bound, ...; the header is line 1
#                         (skip it with NR > 1). A missing column: status 2
#                         (awk does not run), so a check built on it fails.

csv_col() {
  local file=$1 name=$2
  [[ -r $file ]] || { echo "csv_col: cannot read '$file'" >&2; return 2; }
  awk -F, -v name="$name" '
    NR == 1 { for (i = 1; i <= NF; ++i) if ($i == name) { print i; found = 1; break } exit }
    END { if (!found) { printf "csv_col: no column \"%s\" in %s\n", name, FILENAME > "/dev/stderr"; exit 2 } }' \
    "$file"
}

csv_awk() {
  local file=$1 c
  local vars=()
  shift
  while (($#)) && [[ $1 != -- ]]; do
    c=$(csv_col "$file" "$1") || return 2
    vars+=(-v "$1=$c")
    shift
  done
  [[ ${1:-} == -- ]] || { echo "csv_awk: no -- before the awk program" >&2; return 2; }
  shift
  awk -F, "${vars[@]}" "$@" "$file"
}
