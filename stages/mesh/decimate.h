// The decimation every mesh of `seamap mesh` goes through (the tiles of the
// DEM's grid mesh or of the points' surface, the coarser levels of detail).
#pragma once

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

namespace seamap::mesh {

using Mesh = OpenMesh::TriMesh_ArrayKernelT<>;

// OpenMesh's decimater: quadric error as the priority; binary bounds: no
// original vertex farther than `tolerance_m` from the mesh (Hausdorff), no
// face turned by more than `max_normal_change_deg`, no sliver (aspect ratio
// 30) and, with `height_field_only`, no face folded over or steeper than
// about 87 degrees (the mesh stays a height field). Locked vertices stay.
// Requests the status and face normal attributes; deleted elements remain
// until garbage_collection().
void Decimate(Mesh* mesh, double tolerance_m, double max_normal_change_deg, bool height_field_only);

}  // namespace seamap::mesh
