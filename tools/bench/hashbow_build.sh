#!/bin/sh
# Builds tools/bench/hashbow_bench against build/libloopdetect_eval.a + libloopdetect_core.a (configure and build the library first).
set -e
cd "$(dirname "$0")/../.."
LIBS=$(sed -e 's/.*libloopdetect_core.a//' build/CMakeFiles/loopdetect_cli.dir/link.txt)
c++ -O3 -DNDEBUG -std=c++17 -mpopcnt -Wall -Wextra -I. -Iinclude -isystem /usr/include/opencv4 -isystem /usr/include/eigen3 \
  tools/bench/hashbow_bench.cc -o build/hashbow_bench build/libloopdetect_eval.a build/libloopdetect_core.a $LIBS
