// nanobind layer over noisepaint/obj.h, ply.h and mesh.h: file bytes in, arrays out, the GIL
// released while parsing. A MeshError becomes ValueError "line N: reason" (or just the reason);
// noisepaint.meshio puts the file's name in front.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <string>
#include <vector>

#include "noisepaint/mesh.h"
#include "noisepaint/obj.h"
#include "noisepaint/ply.h"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

template <class T>
nb::ndarray<nb::numpy, T> to_array(std::vector<T>&& v, size_t rows, size_t cols) {
    auto* owned = new std::vector<T>(std::move(v));
    nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
    const size_t shape[2] = {rows, cols};
    return nb::ndarray<nb::numpy, T>(owned->data(), cols ? 2 : 1, shape, owner);
}

// `read(data, size)` with the GIL released; a MeshError becomes ValueError "line N: reason".
template <class Read>
auto parse(const nb::bytes& data, Read read) {
    try {
        nb::gil_scoped_release release;
        return read(data.c_str(), data.size());
    } catch (const noisepaint::MeshError& e) {  // the GIL is held again here
        const std::string where = e.line > 0 ? "line " + std::to_string(e.line) + ": " : "";
        throw nb::value_error((where + e.what()).c_str());
    }
}

}  // namespace

void bind_mesh(nb::module_& m) {
    m.def(
        "read_obj",
        [](nb::bytes data) {
            noisepaint::ObjMesh mesh = parse(data, noisepaint::read_obj);
            const size_t nv = mesh.positions.size() / 3, nt = mesh.uvs.size() / 2, nf = mesh.faces.size() / 3;
            nb::dict out;
            out["positions"] = to_array(std::move(mesh.positions), nv, 3);
            out["uvs"] = to_array(std::move(mesh.uvs), nt, 2);
            out["faces"] = to_array(std::move(mesh.faces), nf, 3);
            out["uv_faces"] = to_array(std::move(mesh.uv_faces), nf, 3);
            out["uv_complete"] = mesh.uv_complete;
            out["polygons"] = mesh.polygons;
            return out;
        },
        "data"_a, "An OBJ file's bytes -> dict: positions (n, 3), uvs (k, 2), faces and uv_faces (m, 3, 0-based; "
                  "uv_faces -1 where a face gave none), uv_complete, polygons (fanned).");

    m.def(
        "read_ply",
        [](nb::bytes data) {
            noisepaint::PlyMesh mesh = parse(data, noisepaint::read_ply);
            const size_t nv = mesh.positions.size() / 3, nt = mesh.uvs.size() / 2, nf = mesh.faces.size() / 3;
            nb::dict out;
            out["positions"] = to_array(std::move(mesh.positions), nv, 3);
            out["uvs"] = to_array(std::move(mesh.uvs), nt, 2);
            out["faces"] = to_array(std::move(mesh.faces), nf, 3);
            out["uv_per_corner"] = mesh.uv_per_corner;
            out["polygons"] = mesh.polygons;
            out["strips"] = mesh.strips;
            return out;
        },
        "data"_a, "A PLY file's bytes -> dict: positions (n, 3), uvs (per vertex, or 3 per triangle with "
                  "uv_per_corner), faces (m, 3), polygons (fanned), strips (triangle strips decoded).");

    m.def(
        "weld_exact",
        [](nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu> positions) {
            std::vector<int64_t> kept, remap;
            {
                nb::gil_scoped_release release;
                noisepaint::weld_exact(positions.data(), positions.shape(0), kept, remap);
            }
            const size_t k = kept.size(), n = remap.size();
            return nb::make_tuple(to_array(std::move(kept), k, 0), to_array(std::move(remap), n, 0));
        },
        "positions"_a, "(kept, remap): the first vertex of each distinct position, in order, and each vertex's new index.");

    m.def(
        "mesh_topology",
        [](nb::ndarray<const int64_t, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu> faces, int64_t nv) {
            std::vector<int64_t> edges, counts;
            int64_t pieces = 0;
            {
                nb::gil_scoped_release release;
                const int64_t* F = faces.data();
                const size_t m = faces.shape(0);
                for (size_t i = 0; i < 3 * m; ++i)
                    if (F[i] < 0 || F[i] >= nv) {
                        nb::gil_scoped_acquire acquire;
                        throw nb::value_error("mesh_topology: a face index is out of range");
                    }
                noisepaint::unique_edges(F, m, nv, edges, counts);
                std::vector<uint8_t> used(static_cast<size_t>(nv), 0);
                for (size_t i = 0; i < 3 * m; ++i) used[F[i]] = 1;
                pieces = noisepaint::components(edges.data(), counts.size(), nv, used.data());
            }
            const size_t k = counts.size();
            return nb::make_tuple(to_array(std::move(edges), k, 2), to_array(std::move(counts), k, 0), pieces);
        },
        "faces"_a, "n_vertices"_a,
        "(edges (k, 2) sorted, smaller index first; faces per edge (k,); connected components of the used vertices).");

    m.def(
        "connected_pieces",
        [](nb::ndarray<const int64_t, nb::shape<-1, 2>, nb::c_contig, nb::device::cpu> pairs, int64_t n) {
            if (n < 0) throw nb::value_error("connected_pieces: n must be >= 0");
            const int64_t* P = pairs.data();
            const size_t k = pairs.shape(0);
            for (size_t i = 0; i < 2 * k; ++i)
                if (P[i] < 0 || P[i] >= n) throw nb::value_error("connected_pieces: an index is out of range");
            std::vector<int64_t> labels(static_cast<size_t>(n), -1);
            int64_t pieces = 0;
            {
                nb::gil_scoped_release release;
                const std::vector<uint8_t> used(static_cast<size_t>(n), 1);
                pieces = noisepaint::components(P, k, n, used.data(), labels.data());
            }
            return nb::make_tuple(pieces, to_array(std::move(labels), static_cast<size_t>(n), 0));
        },
        "pairs"_a, "n"_a,
        "Connected pieces of n items joined by pairs (k, 2): (count, each item's piece (n,), numbered 0, 1, ... "
        "in order of their smallest item).");
}
