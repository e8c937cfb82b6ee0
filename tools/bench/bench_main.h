// Every benchmark's main: its figures from benchMain, and a failure (a missing model, bad data)
// said in one line with exit status 1, never an uncaught exception ("terminate called").
#pragma once

#include <cstdio>
#include <exception>

int benchMain(int argc, char** argv);

int main(int argc, char** argv) {
  try {
    return benchMain(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 1;
  }
}
