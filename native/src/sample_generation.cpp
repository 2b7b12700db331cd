#include "sample_generation.h"

namespace ass {

void base_samples(const Run& run, int distance, std::vector<int>& positions, std::uint8_t* classes) {
    positions.clear();
    positions.push_back(run.first);
    classes[run.first] = class_edge;
    // First multiple of `distance` after run.first.
    int x = (run.first / distance + 1) * distance;
    for (; x < run.last; x += distance) {
        positions.push_back(x);
        classes[x] = class_regular;
    }
    if (run.last != run.first) {
        positions.push_back(run.last);
        classes[run.last] = class_edge;
    }
}

}  // namespace ass
