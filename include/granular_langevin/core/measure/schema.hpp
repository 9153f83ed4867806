// A result's keys bound to the struct that holds them (each key declared once, keys.hpp). JSON writers, message
// builders, replica pooling and the key table in docs/cli.md all walk these lists, so no key is written by hand twice.
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <stdexcept>
#include <string>

#include "granular_langevin/core/measure/estimate.hpp"

namespace granular_langevin::core {

// Which scenes report a key. Plate and ThermalWall keys live in a struct only those scenes
// have, so only the dimension is tested where they are written.
enum class Scenes { All, Plate, ThermalWall, TwoD, ThreeD, TwoOrThreeD, Box };

inline const char* to_string(Scenes s) {
  switch (s) {
    case Scenes::All:
      return "all";
    case Scenes::Plate:
      return "vibrating plate";
    case Scenes::ThermalWall:
      return "thermal wall";
    case Scenes::TwoD:
      return "2D";
    case Scenes::ThreeD:
      return "3D";
    case Scenes::TwoOrThreeD:
      return "2D, 3D";
    case Scenes::Box:
      return "periodic box";
  }
  return "?";
}

inline bool reported_in(Scenes s, int dimension) {
  switch (s) {
    case Scenes::TwoD:
      return dimension == 2;
    case Scenes::ThreeD:
      return dimension == 3;
    case Scenes::TwoOrThreeD:
      return dimension >= 2;
    default:
      return true;
  }
}

// A key: the name its JSON key, message field and console label share (an estimate X also
// has X_err), its unit, the scenes that report it and what it is. Every key is declared once,
// in keys.hpp.
struct Key {
  const char* name;
  const char* unit;  // in the scene's units ("1": dimensionless; hatted: scaled by c and g)
  Scenes scenes;
  const char* meaning;
};

// An estimate of a result R: JSON X and X_err, message fields X and X_err.
template <class R>
struct EstimateKey {
  const Key& key;
  Estimate R::*member;
};

// A number of R without an error bar (a constant of the scene or a derived scale).
template <class R>
struct ValueKey {
  const Key& key;
  double R::*member;
};

template <class R, std::size_t N>
void put_keys(nlohmann::json& j, const R& r, const EstimateKey<R> (&keys)[N], int dimension) {
  for (const EstimateKey<R>& k : keys)
    if (reported_in(k.key.scenes, dimension)) put_estimate(j, k.key.name, r.*k.member);
}

template <class R, std::size_t N>
void put_keys(nlohmann::json& j, const R& r, const ValueKey<R> (&keys)[N], int dimension) {
  for (const ValueKey<R>& k : keys)
    if (reported_in(k.key.scenes, dimension)) j[k.key.name] = r.*k.member;
}

// The key table's rows, "| `prefix name` ± `_err` | unit | scenes | meaning |" (values lack "± `_err`").
template <class Entry, std::size_t N>
void key_rows(std::string& out, const Entry (&keys)[N], bool estimates, const char* prefix = "") {
  for (const auto& entry : keys) {
    const Key& k = entry.key;
    out += std::string("| `") + prefix + k.name + "`" + (estimates ? " ± `_err`" : "") + " | " + k.unit + " | " +
           to_string(k.scenes) + " | " + k.meaning + " |\n";
  }
}

// A message's fields for a result's keys: the builders walk the schema and look each key up
// here, so a key the message lacks fails at the first message, not silently.
template <class M>
struct MessageField {
  const char* name;
  double M::*value;
  double M::*error;  // nullptr for a value
};

template <class M, std::size_t K>
const MessageField<M>* find_field(const MessageField<M> (&fields)[K], const char* name) {
  for (const MessageField<M>& f : fields)
    if (std::string(f.name) == name) return &f;
  return nullptr;
}

// Every key of the table reported in the dimension goes to its field; with every_key false
// (a message carrying a subset) keys without a field are skipped, but each field must name a key.
template <class M, class R, std::size_t N, std::size_t K>
void put_fields(M& m, const R& r, const EstimateKey<R> (&keys)[N], const MessageField<M> (&fields)[K], int dimension,
                bool every_key = true) {
  if (!every_key)
    for (const MessageField<M>& f : fields) {
      bool known = false;
      for (const EstimateKey<R>& k : keys) known = known || std::string(k.key.name) == f.name;
      if (!known) throw std::logic_error(std::string("message field for an unknown key ") + f.name);
    }
  for (const EstimateKey<R>& k : keys) {
    if (!reported_in(k.key.scenes, dimension)) continue;
    const MessageField<M>* f = find_field(fields, k.key.name);
    if (!f || !f->error) {
      if (every_key) throw std::logic_error(std::string("the message has no field for the estimate ") + k.key.name);
      continue;
    }
    m.*(f->value) = (r.*k.member).value;
    m.*(f->error) = (r.*k.member).error;
  }
}

template <class M, class R, std::size_t N, std::size_t K>
void put_fields(M& m, const R& r, const ValueKey<R> (&keys)[N], const MessageField<M> (&fields)[K], int dimension) {
  for (const ValueKey<R>& k : keys) {
    if (!reported_in(k.key.scenes, dimension)) continue;
    const MessageField<M>* f = find_field(fields, k.key.name);
    if (!f) throw std::logic_error(std::string("the message has no field for the value ") + k.key.name);
    m.*(f->value) = r.*k.member;
  }
}

}  // namespace granular_langevin::core
