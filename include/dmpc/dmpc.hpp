#pragma once
/// \file
/// \brief Umbrella header: everything dmpc offers, in the order data flows through a controller.

/// \namespace dmpc
/// \brief Model predictive control using the discrete model directly: discrete models and c2d
/// (eqs. (1)–(2)), the condensed prediction W, Z (eqs. (5)–(9)), weights and unconstrained gains
/// (eqs. (10)–(12)), constraint stacking (eqs. (13)–(23)), QP solvers, the receding-horizon
/// Controller, and the nonlinear tools of Example 4 (simulation, linearisation, pole placement,
/// observers, NLP solvers). Internals live in dmpc::detail and are not part of the API.

// clang-format off
#include "dmpc/types.hpp"
#include "dmpc/model.hpp"
#include "dmpc/delay_states.hpp"
#include "dmpc/state_space.hpp"
#include "dmpc/transfer_function.hpp"
#include "dmpc/prediction.hpp"
#include "dmpc/weights.hpp"
#include "dmpc/gains.hpp"
#include "dmpc/constraints.hpp"
#include "dmpc/qp/qp.hpp"
#include "dmpc/simulation.hpp"
#include "dmpc/closed_loop.hpp"  // its CSV writer: dmpc/closed_loop_csv.hpp (needs <fstream>)
#include "dmpc/linearisation.hpp"
#include "dmpc/place.hpp"
#include "dmpc/observer.hpp"
#include "dmpc/riccati.hpp"
#include "dmpc/estimation.hpp"
#include "dmpc/nlp.hpp"
#include "dmpc/controller.hpp"
#include "dmpc/tracking_mpc.hpp"
// clang-format on
