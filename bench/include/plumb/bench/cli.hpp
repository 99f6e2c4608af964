// Small pieces every `plumb` subcommand's argument loop shares.
#pragma once

namespace plumb::bench {

// The value after option argv[*i] (advancing *i), or, when it is missing, a
// "plumb CMD: NAME needs a value" message and exit status 2.
const char* option_value(int argc, char** argv, int* i, const char* cmd, const char* name);

}  // namespace plumb::bench
