#pragma once

#include <string>
#include <vector>

#include "sim/physics/world.h"
#include "sim/scene/scene.h"

namespace tra::sim {

/// The layout of a scene's low-dimensional object state (robomimic's `obs/object`): the scene's
/// objects in manifest order, each contributing
///   - a rigid object, container or surface: position (3, m, world frame) then orientation as a
///     unit quaternion (4: w, x, y, z, sign chosen so that w >= 0), 7 values;
///   - a drawer: its opening (1, m, 0 = closed);
///   - a cloth: its four corner elements then its centre (5 points of 3, m): corners in grid
///     order (0, 0), (0, last), (last, 0), (last, last); the centre is the mean of all elements.
struct ObjectStateLayout {
  struct Field {
    std::string object;
    ObjectKind kind = ObjectKind::kRigid;
    int offset = 0;  ///< index of the field's first value
    int size = 0;    ///< 7, 1 or 15 as above
    /// Offsets (within the whole state) of this object's positions: one for a rigid object,
    /// none for a drawer, five for a cloth (corners, then centre).
    std::vector<int> position_offsets;
  };
  std::vector<Field> fields;
  int size = 0;  ///< values in all
};

/// The layout of `scene`'s object state.
ObjectStateLayout object_state_layout(const Scene& scene);

/// The world's object state now, in the order of object_state_layout(world.scene()).
std::vector<double> object_state(const World& world);

/// The object state of each of `states` (saved from a world of the same scene and build),
/// restored into `world` one after the other; `world` is left in the last of them. For episode
/// files recorded before object states were stored.
std::vector<std::vector<double>> object_states_of(World& world,
                                                  const std::vector<WorldState>& states);

}  // namespace tra::sim
