#pragma once
// The flag parser moved to libs/core (tn/core/args.hpp) so that tn::node's daemon application
// object can use it too; the `tn` subcommands keep including "args.hpp".
#include "tn/core/args.hpp"
