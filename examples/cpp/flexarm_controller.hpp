// flexarm's controllers in a C++ real-time host, over the C ABI (crates/flexarm-ffi/include/flexarm.h).
//
// flexarm::Controller owns a handle (RAII, movable, not copyable); construction and reset throw
// flexarm::Error, the real-time step does not (it returns the status code).
// flexarm::ChainController has the shape of a ros2_control controller (on_configure, on_activate,
// update(time, period) over state and command interfaces held as preallocated arrays), without a
// dependency on ROS: a ros2_control ControllerInterface copies its interfaces into these arrays and
// calls update from its own. Its update allocates nothing.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "flexarm.h"

namespace flexarm {

/// A flexarm status code and its message.
class Error : public std::runtime_error {
  public:
    Error(int code, const std::string &what) : std::runtime_error(what), code_(code) {}
    int code() const noexcept { return code_; }

  private:
    int code_;
};

/// A scenario's controller with its reference.
class Controller {
  public:
    explicit Controller(const std::string &scenario) {
        int s = flexarm_controller_load(scenario.c_str(), &c_);
        if (s != FLEXARM_OK) {
            throw Error(s, flexarm_last_error());
        }
        flexarm_controller_sizes(c_, &n_, &m_, &dim_);
    }
    ~Controller() { flexarm_controller_free(c_); }
    Controller(const Controller &) = delete;
    Controller &operator=(const Controller &) = delete;
    Controller(Controller &&o) noexcept : c_(std::exchange(o.c_, nullptr)), n_(o.n_), m_(o.m_), dim_(o.dim_) {}
    Controller &operator=(Controller &&o) noexcept {
        std::swap(c_, o.c_);
        std::swap(n_, o.n_);
        std::swap(m_, o.m_);
        std::swap(dim_, o.dim_);
        return *this;
    }

    std::size_t n() const noexcept { return n_; }
    std::size_t m() const noexcept { return m_; }
    std::size_t dim() const noexcept { return dim_; }
    double period() const noexcept { return flexarm_controller_period(c_); }
    std::size_t samples() const noexcept { return flexarm_controller_samples(c_); }

    void reset() {
        int s = flexarm_controller_reset(c_);
        if (s != FLEXARM_OK) {
            throw Error(s, flexarm_last_error());
        }
    }

    /// One step (real-time safe: no allocation, no exception); FLEXARM_OK or a FLEXARM_ERR_* code.
    int step(std::size_t k, const double *q, const double *delta, const double *p, const double *qdot,
             double *command) noexcept {
        const FlexarmMeasurement y{q, n_, delta, m_, p, dim_, qdot, qdot != nullptr ? n_ : 0, nullptr, 0};
        return flexarm_controller_step(c_, k, &y, command, n_);
    }

  private:
    FlexarmController *c_ = nullptr;
    std::size_t n_ = 0, m_ = 0, dim_ = 0;
};

/// A ros2_control-shaped controller of a flexible chain: state interfaces (joint positions and
/// velocities, the strain-gauge deflections, the end point) in, effort commands out.
class ChainController {
  public:
    enum class CallbackReturn { SUCCESS, FAILURE };
    enum class ReturnType { OK, ERROR };

    /// Loads the scenario's controller and sizes the interfaces (allocation happens here).
    CallbackReturn on_configure(const std::string &scenario) {
        try {
            ctl_.emplace_back(scenario);
        } catch (const Error &e) {
            last_error_ = e.what();
            return CallbackReturn::FAILURE;
        }
        const Controller &c = ctl_.back();
        position.assign(c.n(), 0.0);
        velocity.assign(c.n(), 0.0);
        deflection.assign(c.m(), 0.0);
        end_point.assign(c.dim(), 0.0);
        effort_command.assign(c.n(), 0.0);
        return CallbackReturn::SUCCESS;
    }

    /// Resets the controller; the next update is sample 0.
    CallbackReturn on_activate() {
        if (ctl_.empty()) {
            return CallbackReturn::FAILURE;
        }
        ctl_.back().reset();
        k_ = 0;
        return CallbackReturn::SUCCESS;
    }

    /// One control period: reads the state interfaces, writes effort_command. No allocation.
    ReturnType update(double /*time*/, double /*period*/) noexcept {
        if (ctl_.empty()) {
            return ReturnType::ERROR;
        }
        int s = ctl_.back().step(k_, position.data(), deflection.data(), end_point.data(), velocity.data(),
                                 effort_command.data());
        if (s != FLEXARM_OK) {
            return ReturnType::ERROR;
        }
        ++k_;
        return ReturnType::OK;
    }

    const std::string &last_error() const noexcept { return last_error_; }

    // The interfaces (sized by on_configure).
    std::vector<double> position, velocity, deflection, end_point, effort_command;

  private:
    std::vector<Controller> ctl_;  // zero or one: a controller is configured or not
    std::size_t k_ = 0;
    std::string last_error_;
};

}  // namespace flexarm
