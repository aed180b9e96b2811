#pragma once
/// \file
/// \brief Umbrella header: everything dmpc offers, in the order data flows through a controller.

#include "dmpc/gains.hpp"
#include "dmpc/model.hpp"
#include "dmpc/prediction.hpp"
#include "dmpc/simulation.hpp"
#include "dmpc/types.hpp"
#include "dmpc/weights.hpp"
