#include "decimate.h"

#include <array>

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModAspectRatioT.hh>
#include <OpenMesh/Tools/Decimater/ModHausdorffT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include "seamap/core/error.h"

namespace seamap::mesh {
namespace {

// Keeps the decimated mesh a height field, as the DEM is: a collapse is
// refused when a face around the removed vertex would fold over (its
// footprint turn clockwise) or stand steeper than about 87 degrees.
template <class MeshT>
class ModHeightFieldT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModHeightFieldT, MeshT, HeightField);
  explicit ModHeightFieldT(MeshT& mesh) : Base(mesh, true) {}
  float collapse_priority(const CollapseInfo& ci) override {
    constexpr float kMinUp = 0.05f;  // the unit normal's least upward component
    const Mesh& m = Base::mesh();
    for (const auto fh : m.vf_range(ci.v0)) {
      if (fh == ci.fl || fh == ci.fr) continue;
      std::array<typename Mesh::Point, 3> p;
      int j = 0;
      for (const auto v : m.fv_range(fh)) p[j++] = v == ci.v0 ? ci.p1 : m.point(v);
      const typename Mesh::Normal n = (p[1] - p[0]) % (p[2] - p[0]);
      if (!(n[2] > kMinUp * n.norm())) return Base::ILLEGAL_COLLAPSE;
    }
    return Base::LEGAL_COLLAPSE;
  }
};

}  // namespace

void Decimate(Mesh* mesh, double tolerance_m, double max_normal_change_deg, bool height_field_only) {
  mesh->request_vertex_status();
  mesh->request_edge_status();
  mesh->request_halfedge_status();
  mesh->request_face_status();
  mesh->request_face_normals();
  mesh->update_face_normals();
  using Decimater = OpenMesh::Decimater::DecimaterT<Mesh>;
  Decimater decimater(*mesh);
  OpenMesh::Decimater::ModQuadricT<Mesh>::Handle quadric;
  OpenMesh::Decimater::ModHausdorffT<Mesh>::Handle hausdorff;
  OpenMesh::Decimater::ModNormalFlippingT<Mesh>::Handle flipping;
  // No slivers: a degenerate face along a tile border would overlap the
  // neighbouring tile's faces.
  OpenMesh::Decimater::ModAspectRatioT<Mesh>::Handle aspect;
  ModHeightFieldT<Mesh>::Handle height_field;
  decimater.add(aspect);
  decimater.module(aspect).set_aspect_ratio(30.f);
  decimater.add(quadric);
  decimater.add(hausdorff);
  decimater.add(flipping);
  if (height_field_only) decimater.add(height_field);
  decimater.module(quadric).unset_max_err();  // the priority
  decimater.module(hausdorff).set_tolerance(static_cast<float>(tolerance_m));
  decimater.module(flipping).set_max_normal_deviation(max_normal_change_deg);
  if (!decimater.initialize()) throw Error("mesh: OpenMesh's decimater did not initialise");
  decimater.decimate();
}

}  // namespace seamap::mesh
