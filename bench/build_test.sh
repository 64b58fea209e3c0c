#!/bin/sh
# Builds only test/hashbow_index_test.cc (the full loopdetect_tests target takes long on 2 cores).
set -e
cd "$(dirname "$0")/.."
LIBS=$(sed -e 's/.*libloopdetect.a//' build/CMakeFiles/loopdetect_cli.dir/link.txt)
c++ -O2 -std=c++17 -mpopcnt -Wall -Wextra -Wpedantic -I. -Iinclude -isystem /usr/include/opencv4 -isystem /usr/include/eigen3 \
  -DLOOPDETECT_TEST_DATA_DIR=\"$PWD/test/data\" -DLOOPDETECT_SOURCE_DIR=\"$PWD\" \
  test/hashbow_index_test.cc -o build/hashbow_index_test build/libloopdetect.a $LIBS -lgtest -lgtest_main -lpthread
