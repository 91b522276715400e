// The C++ host of examples/c/replay.c's protocol, through flexarm::ChainController (a
// ros2_control-shaped controller, examples/cpp/flexarm_controller.hpp): the measurements of one
// sample per line (k, q, delta, p, qdot as hex floats) into the state interfaces, update(), the
// effort command out as hex floats.
//
//   c++ -std=c++17 -I crates/flexarm-ffi/include -I examples/cpp examples/cpp/replay.cpp -L target/release -lflexarm_ffi
#include <cstdio>
#include <vector>

#include "flexarm_controller.hpp"

int main(int argc, char **argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: %s SCENARIO.ron MEASUREMENTS\n", argv[0]);
        return 2;
    }
    flexarm::ChainController ctl;
    if (ctl.on_configure(argv[1]) != flexarm::ChainController::CallbackReturn::SUCCESS) {
        std::fprintf(stderr, "configure: %s\n", ctl.last_error().c_str());
        return 2;
    }
    ctl.on_activate();
    std::FILE *f = std::fopen(argv[2], "r");
    if (f == nullptr) {
        return 2;
    }
    const std::size_t n = ctl.position.size(), m = ctl.deflection.size(), dim = ctl.end_point.size();
    std::vector<double> row(1 + n + m + dim + n);
    int rc = 0;
    for (;;) {
        std::size_t i = 0;
        for (; i < row.size(); i++) {
            if (std::fscanf(f, "%la", &row[i]) != 1) {
                break;
            }
        }
        if (i == 0) {
            break;
        }
        const double *r = row.data() + 1;
        for (std::size_t j = 0; j < n; j++) ctl.position[j] = r[j];
        for (std::size_t j = 0; j < m; j++) ctl.deflection[j] = r[n + j];
        for (std::size_t j = 0; j < dim; j++) ctl.end_point[j] = r[n + m + j];
        for (std::size_t j = 0; j < n; j++) ctl.velocity[j] = r[n + m + dim + j];
        if (ctl.update(0.0, 0.0) != flexarm::ChainController::ReturnType::OK) {
            std::fprintf(stderr, "update: %s\n", flexarm_last_error());
            rc = 2;
            break;
        }
        for (std::size_t j = 0; j < n; j++) std::printf(j + 1 < n ? "%a " : "%a\n", ctl.effort_command[j]);
    }
    std::fclose(f);
    return rc;
}
