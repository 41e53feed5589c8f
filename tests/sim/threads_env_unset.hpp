// A test fixture that unsets STAPLESIM_THREADS for its tests and restores it afterwards: CI's
// override would make every world one-threaded, and the two-thread tests compare 1 and 2 threads.
#pragma once
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

class ThreadsEnvUnset : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const char* e = std::getenv("STAPLESIM_THREADS")) saved_ = e, had_ = true;
    unsetenv("STAPLESIM_THREADS");
  }
  void TearDown() override {
    if (had_) setenv("STAPLESIM_THREADS", saved_.c_str(), 1);
  }
  std::string saved_;
  bool had_ = false;
};
