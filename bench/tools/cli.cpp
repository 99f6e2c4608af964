#include "plumb/bench/cli.hpp"

#include <cstdio>
#include <cstdlib>

namespace plumb::bench {

const char* option_value(int argc, char** argv, int* i, const char* cmd, const char* name) {
    if (*i + 1 >= argc) {
        std::fprintf(stderr, "plumb %s: %s needs a value\n", cmd, name);
        std::exit(2);
    }
    return argv[++*i];
}

}  // namespace plumb::bench
