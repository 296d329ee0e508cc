// octomap_reference — reference-data generator for the Rust OctoMap-compatible
// octree. Links against the real OctoMap library (tested with Debian's
// liboctomap-dev 1.9.7); build with scripts/octomap/build.sh.
//
// Subcommands
//   octomap_reference build SCANS OUTDIR
//       Inserts every scan into an OcTree (insertPointCloud, lazy_eval=false,
//       discretize=false) and writes, in this order:
//         reference_leaves.txt     leaf dump of the tree as built
//         reference.ot             tree.write()  (full log-odds, .ot format)
//         reference_stats.txt      "size N" / "leafs N" / "memory_usage N"
//         reference.bt             tree.writeBinary() (converts the tree to
//                                  maximum likelihood and prunes it)
//         reference_ml_leaves.txt  leaf dump after writeBinary
//       Also builds a ColorOcTree from the same scans, colours every in-range
//       endpoint with palette(label) = ((l*37)%256, (l*91)%256, (l*173)%256)
//       via setNodeColor (file order, later points overwrite), calls
//       updateInnerOccupancy() and writes
//         reference_color.ot, reference_color_leaves.txt
//   octomap_reference dump FILE OUT
//       Reads FILE (.bt -> OcTree::readBinary; anything else ->
//       AbstractOcTree::read, OcTree or ColorOcTree) and writes its leaf dump.
//   octomap_reference bench SCANS REPEATS
//       Times insertPointCloud and computeUpdate per scan (median over
//       REPEATS fresh trees) and prints
//         scan <i> points <n> insert_ms <m> discretize_ms <m>
//         total insert_ms <median of per-repeat totals>
//         leafs <n> memory_usage <bytes>
//
// Scans file (text; '#' lines and blank lines are ignored):
//   resolution 0.1          (double)
//   max_range 4.0           (double; negative = unlimited)
//   scans 2
//   scan origin X Y Z points N     (origin parsed as f32 with strtof)
//   x y z label                    (N lines; f32 via strtof, label 0..255)
//   ...
// A malformed file is rejected with a message on stderr and exit code 2.
//
// Leaf dump format (text): first line
//   # leaves <count> resolution <res %.17g>
// then one line per leaf, sorted lexicographically as strings:
//   k0 k1 k2 depth logodds [r g b]
// where (k0,k1,k2) = leaf_iterator::getIndexKey() (key with the bits below
// the node's depth cleared), depth = getDepth(), logodds printed with %.9g,
// and r g b only for a ColorOcTree.

#include <octomap/octomap.h>
#include <octomap/ColorOcTree.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Point {
  float x, y, z;
  int label;
};

struct Scan {
  float ox, oy, oz;
  std::vector<Point> points;
};

struct ScanFile {
  double resolution = 0.0;
  double max_range = -1.0;
  std::vector<Scan> scans;
};

[[noreturn]] void fail_input(const std::string& file, int line, const std::string& msg) {
  std::fprintf(stderr, "octomap_reference: %s:%d: %s\n", file.c_str(), line, msg.c_str());
  std::exit(2);
}

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream is(s);
  std::string tok;
  while (is >> tok) out.push_back(tok);
  return out;
}

bool parse_f32(const std::string& s, float& out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  float v = std::strtof(s.c_str(), &end);
  if (end != s.c_str() + s.size()) return false;
  if (errno == ERANGE && std::isinf(v)) return false;
  if (!std::isfinite(v)) return false;
  out = v;
  return true;
}

bool parse_f64(const std::string& s, double& out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) return false;
  if (!std::isfinite(v)) return false;
  out = v;
  return true;
}

bool parse_long(const std::string& s, long& out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  long v = std::strtol(s.c_str(), &end, 10);
  if (end != s.c_str() + s.size() || errno == ERANGE) return false;
  out = v;
  return true;
}

ScanFile read_scans(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "octomap_reference: cannot open scans file '%s'\n", path.c_str());
    std::exit(2);
  }
  ScanFile sf;
  bool have_res = false, have_range = false, have_count = false;
  long expected_scans = 0;
  long remaining_points = 0;  // points still expected in the current scan
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::vector<std::string> t = split_ws(line);

    if (remaining_points > 0) {
      if (t.size() != 4) fail_input(path, lineno, "expected point line 'x y z label'");
      Point p;
      long label;
      if (!parse_f32(t[0], p.x) || !parse_f32(t[1], p.y) || !parse_f32(t[2], p.z))
        fail_input(path, lineno, "bad point coordinate");
      if (!parse_long(t[3], label) || label < 0 || label > 255)
        fail_input(path, lineno, "label must be an integer in 0..255");
      p.label = static_cast<int>(label);
      sf.scans.back().points.push_back(p);
      --remaining_points;
      continue;
    }

    if (t[0] == "resolution") {
      if (have_res) fail_input(path, lineno, "duplicate 'resolution'");
      if (t.size() != 2 || !parse_f64(t[1], sf.resolution) || !(sf.resolution > 0.0))
        fail_input(path, lineno, "expected 'resolution <positive number>'");
      have_res = true;
    } else if (t[0] == "max_range") {
      if (have_range) fail_input(path, lineno, "duplicate 'max_range'");
      if (t.size() != 2 || !parse_f64(t[1], sf.max_range))
        fail_input(path, lineno, "expected 'max_range <number>'");
      have_range = true;
    } else if (t[0] == "scans") {
      if (have_count) fail_input(path, lineno, "duplicate 'scans'");
      if (t.size() != 2 || !parse_long(t[1], expected_scans) || expected_scans < 0)
        fail_input(path, lineno, "expected 'scans <count>'");
      have_count = true;
    } else if (t[0] == "scan") {
      if (!have_res || !have_range || !have_count)
        fail_input(path, lineno, "'resolution', 'max_range' and 'scans' must precede the first scan");
      if (static_cast<long>(sf.scans.size()) >= expected_scans)
        fail_input(path, lineno, "more scans than declared by 'scans'");
      Scan s;
      long n;
      if (t.size() != 7 || t[1] != "origin" || t[5] != "points" || !parse_f32(t[2], s.ox) ||
          !parse_f32(t[3], s.oy) || !parse_f32(t[4], s.oz) || !parse_long(t[6], n) || n < 0)
        fail_input(path, lineno, "expected 'scan origin X Y Z points N'");
      s.points.reserve(static_cast<size_t>(n));
      sf.scans.push_back(std::move(s));
      remaining_points = n;
    } else {
      fail_input(path, lineno, "unknown keyword '" + t[0] + "'");
    }
  }
  if (remaining_points > 0) fail_input(path, lineno, "file ends inside a scan (missing point lines)");
  if (!have_res) fail_input(path, lineno, "missing 'resolution'");
  if (!have_range) fail_input(path, lineno, "missing 'max_range'");
  if (!have_count) fail_input(path, lineno, "missing 'scans'");
  if (static_cast<long>(sf.scans.size()) != expected_scans)
    fail_input(path, lineno, "declared " + std::to_string(expected_scans) + " scans, found " +
                                 std::to_string(sf.scans.size()));
  return sf;
}

octomap::Pointcloud to_cloud(const Scan& s) {
  octomap::Pointcloud cloud;
  cloud.reserve(s.points.size());
  for (const Point& p : s.points) cloud.push_back(p.x, p.y, p.z);
  return cloud;
}

octomap::point3d origin_of(const Scan& s) { return octomap::point3d(s.ox, s.oy, s.oz); }

// --- leaf dump -------------------------------------------------------------

std::string leaf_line(const octomap::OcTree::leaf_iterator& it) {
  octomap::OcTreeKey k = it.getIndexKey();
  char buf[128];
  std::snprintf(buf, sizeof buf, "%u %u %u %u %.9g", unsigned(k[0]), unsigned(k[1]),
                unsigned(k[2]), it.getDepth(), double(it->getLogOdds()));
  return buf;
}

std::string leaf_line(const octomap::ColorOcTree::leaf_iterator& it) {
  octomap::OcTreeKey k = it.getIndexKey();
  octomap::ColorOcTreeNode::Color c = it->getColor();
  char buf[160];
  std::snprintf(buf, sizeof buf, "%u %u %u %u %.9g %u %u %u", unsigned(k[0]), unsigned(k[1]),
                unsigned(k[2]), it.getDepth(), double(it->getLogOdds()), unsigned(c.r),
                unsigned(c.g), unsigned(c.b));
  return buf;
}

template <class TREE>
size_t count_leaves(const TREE& tree) {
  size_t n = 0;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) ++n;
  return n;
}

template <class TREE>
void write_leaf_dump(const TREE& tree, const std::string& path) {
  std::vector<std::string> lines;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it)
    lines.push_back(leaf_line(it));
  std::sort(lines.begin(), lines.end());
  std::ofstream out(path);
  if (!out) {
    std::fprintf(stderr, "octomap_reference: cannot write '%s'\n", path.c_str());
    std::exit(1);
  }
  char head[128];
  std::snprintf(head, sizeof head, "# leaves %zu resolution %.17g", lines.size(),
                tree.getResolution());
  out << head << '\n';
  for (const std::string& l : lines) out << l << '\n';
  if (!out) {
    std::fprintf(stderr, "octomap_reference: error writing '%s'\n", path.c_str());
    std::exit(1);
  }
}

void check_written(bool ok, const std::string& path) {
  if (!ok) {
    std::fprintf(stderr, "octomap_reference: failed to write '%s'\n", path.c_str());
    std::exit(1);
  }
}

// --- subcommands -----------------------------------------------------------

std::array<uint8_t, 3> palette(int l) {
  return {uint8_t((l * 37) % 256), uint8_t((l * 91) % 256), uint8_t((l * 173) % 256)};
}

int cmd_build(const std::string& scans_path, const std::string& outdir) {
  ScanFile sf = read_scans(scans_path);
  std::error_code ec;
  std::filesystem::create_directories(outdir, ec);
  if (ec) {
    std::fprintf(stderr, "octomap_reference: cannot create '%s': %s\n", outdir.c_str(),
                 ec.message().c_str());
    return 1;
  }
  auto out = [&](const char* name) { return (std::filesystem::path(outdir) / name).string(); };

  octomap::OcTree tree(sf.resolution);
  for (const Scan& s : sf.scans)
    tree.insertPointCloud(to_cloud(s), origin_of(s), sf.max_range, /*lazy_eval=*/false,
                          /*discretize=*/false);

  write_leaf_dump(tree, out("reference_leaves.txt"));
  check_written(tree.write(out("reference.ot")), out("reference.ot"));
  {
    std::ofstream st(out("reference_stats.txt"));
    st << "size " << tree.size() << '\n'
       << "leafs " << count_leaves(tree) << '\n'
       << "memory_usage " << tree.memoryUsage() << '\n';
    check_written(bool(st), out("reference_stats.txt"));
  }
  check_written(tree.writeBinary(out("reference.bt")), out("reference.bt"));
  write_leaf_dump(tree, out("reference_ml_leaves.txt"));

  octomap::ColorOcTree ctree(sf.resolution);
  for (const Scan& s : sf.scans)
    ctree.insertPointCloud(to_cloud(s), origin_of(s), sf.max_range, /*lazy_eval=*/false,
                           /*discretize=*/false);
  for (const Scan& s : sf.scans) {
    const octomap::point3d o = origin_of(s);
    for (const Point& p : s.points) {
      // Same range test as OccupancyOcTreeBase::computeUpdate.
      const octomap::point3d q(p.x, p.y, p.z);
      if (sf.max_range < 0.0 || (q - o).norm() <= sf.max_range) {
        auto c = palette(p.label);
        ctree.setNodeColor(p.x, p.y, p.z, c[0], c[1], c[2]);
      }
    }
  }
  ctree.updateInnerOccupancy();
  check_written(ctree.write(out("reference_color.ot")), out("reference_color.ot"));
  write_leaf_dump(ctree, out("reference_color_leaves.txt"));
  return 0;
}

bool ends_with(const std::string& s, const std::string& suf) {
  return s.size() >= suf.size() && s.compare(s.size() - suf.size(), suf.size(), suf) == 0;
}

int cmd_dump(const std::string& file, const std::string& outpath) {
  if (ends_with(file, ".bt")) {
    octomap::OcTree tree(0.1);
    if (!tree.readBinary(file)) {
      std::fprintf(stderr, "octomap_reference: failed to read binary octree '%s'\n", file.c_str());
      return 2;
    }
    write_leaf_dump(tree, outpath);
    return 0;
  }
  octomap::AbstractOcTree* t = octomap::AbstractOcTree::read(file);
  if (!t) {
    std::fprintf(stderr, "octomap_reference: failed to read octree '%s'\n", file.c_str());
    return 2;
  }
  int rc = 0;
  if (auto* ct = dynamic_cast<octomap::ColorOcTree*>(t)) {
    write_leaf_dump(*ct, outpath);
  } else if (auto* ot = dynamic_cast<octomap::OcTree*>(t)) {
    write_leaf_dump(*ot, outpath);
  } else {
    std::fprintf(stderr, "octomap_reference: '%s' holds an unsupported tree type '%s'\n",
                 file.c_str(), t->getTreeType().c_str());
    rc = 2;
  }
  delete t;
  return rc;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int cmd_bench(const std::string& scans_path, const std::string& repeats_str) {
  long repeats;
  if (!parse_long(repeats_str, repeats) || repeats < 1) {
    std::fprintf(stderr, "octomap_reference: REPEATS must be a positive integer\n");
    return 2;
  }
  ScanFile sf = read_scans(scans_path);
  // Clouds are built once, outside the timed regions.
  std::vector<octomap::Pointcloud> clouds;
  for (const Scan& s : sf.scans) clouds.push_back(to_cloud(s));

  using clock = std::chrono::steady_clock;
  auto ms = [](clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
  const size_t ns = sf.scans.size();
  std::vector<std::vector<double>> insert_ms(ns), disc_ms(ns);
  std::vector<double> totals;
  size_t leafs = 0, mem = 0;
  for (long r = 0; r < repeats; ++r) {
    octomap::OcTree tree(sf.resolution);
    double total = 0.0;
    for (size_t i = 0; i < ns; ++i) {
      const octomap::point3d o = origin_of(sf.scans[i]);
      {
        // computeUpdate is public in OccupancyOcTreeBase (1.9.7); it only
        // reads the tree's key geometry, so timing it on the live tree is fine.
        octomap::KeySet free_cells, occupied_cells;
        auto t0 = clock::now();
        tree.computeUpdate(clouds[i], o, free_cells, occupied_cells, sf.max_range);
        auto t1 = clock::now();
        disc_ms[i].push_back(ms(t1 - t0));
      }
      auto t0 = clock::now();
      tree.insertPointCloud(clouds[i], o, sf.max_range, /*lazy_eval=*/false, /*discretize=*/false);
      auto t1 = clock::now();
      insert_ms[i].push_back(ms(t1 - t0));
      total += ms(t1 - t0);
    }
    totals.push_back(total);
    if (r == repeats - 1) {
      leafs = count_leaves(tree);
      mem = tree.memoryUsage();
    }
  }
  for (size_t i = 0; i < ns; ++i)
    std::printf("scan %zu points %zu insert_ms %.6f discretize_ms %.6f\n", i,
                sf.scans[i].points.size(), median(insert_ms[i]), median(disc_ms[i]));
  std::printf("total insert_ms %.6f\n", median(totals));
  std::printf("leafs %zu memory_usage %zu\n", leafs, mem);
  return 0;
}

void usage() {
  std::fprintf(stderr,
               "usage:\n"
               "  octomap_reference build SCANS OUTDIR\n"
               "  octomap_reference dump FILE OUT\n"
               "  octomap_reference bench SCANS REPEATS\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    usage();
    return 2;
  }
  const std::string cmd = argv[1];
  if (cmd == "build") return cmd_build(argv[2], argv[3]);
  if (cmd == "dump") return cmd_dump(argv[2], argv[3]);
  if (cmd == "bench") return cmd_bench(argv[2], argv[3]);
  usage();
  return 2;
}
