// Every benchmark's main: its figures from benchMain, and a failure (a missing model, bad data)
// said in one line with exit status 1, never an uncaught exception ("terminate called").
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

int benchMain(int argc, char** argv);

// The environment variable's value, or `fallback` when it is not set.
inline std::string benchEnv(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v ? v : fallback;
}

int main(int argc, char** argv) {
  try {
    return benchMain(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 1;
  }
}
