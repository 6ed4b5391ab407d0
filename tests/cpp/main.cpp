// Catch2 main, compiled once and linked into every C++ test executable.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
