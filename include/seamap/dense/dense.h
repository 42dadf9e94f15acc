// The dense stage's subcommands.
#pragma once

namespace CLI {
class App;
}

namespace seamap {

// `seamap disparity LEFT RIGHT --output DISP.tif`: one rectified pair's disparity.
void AddDisparityCommand(CLI::App* app);

}  // namespace seamap
