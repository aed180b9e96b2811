#pragma once
/// \file
/// \brief Umbrella header: everything dmpc offers, in the order data flows through a controller.

// clang-format off
#include "dmpc/types.hpp"
#include "dmpc/model.hpp"
#include "dmpc/prediction.hpp"
#include "dmpc/weights.hpp"
#include "dmpc/gains.hpp"
#include "dmpc/constraints.hpp"
#include "dmpc/qp/qp.hpp"
#include "dmpc/simulation.hpp"
#include "dmpc/linearisation.hpp"
#include "dmpc/place.hpp"
#include "dmpc/observer.hpp"
#include "dmpc/nlp.hpp"
#include "dmpc/controller.hpp"
// clang-format on
