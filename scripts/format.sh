#!/usr/bin/env bash
# Formats the C++ files a change touches with the repository's .clang-format.
# Usage: scripts/format.sh [BASE] (default: HEAD, i.e. the uncommitted change).
set -euo pipefail
cd "$(dirname "$0")/.."
base="${1:-HEAD}"
mapfile -t files < <( (git diff --name-only --diff-filter=AM "$base" -- '*.cc' '*.h'; git ls-files --others --exclude-standard -- '*.cc' '*.h') | sort -u)
if [ ${#files[@]} -eq 0 ]; then echo "format: no C++ file changed since $base"; exit 0; fi
clang-format -i "${files[@]}"
echo "format: ${#files[@]} files formatted"
