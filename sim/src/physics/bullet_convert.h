#pragma once

// MuJoCo's numbers (double) as Bullet's (btScalar, float in Debian's build).

#include <LinearMath/btQuaternion.h>
#include <LinearMath/btVector3.h>
#include <mujoco/mujoco.h>

namespace tra::sim {

inline btVector3 bt_vector(const mjtNum* v) {
  return {static_cast<btScalar>(v[0]), static_cast<btScalar>(v[1]), static_cast<btScalar>(v[2])};
}

/// MuJoCo's quaternion is w, x, y, z; Bullet's x, y, z, w.
inline btQuaternion bt_quaternion(const mjtNum* q) {
  return {static_cast<btScalar>(q[1]), static_cast<btScalar>(q[2]), static_cast<btScalar>(q[3]),
          static_cast<btScalar>(q[0])};
}

}  // namespace tra::sim
