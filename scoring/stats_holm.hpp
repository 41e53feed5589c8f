// Holm (1979) step-down adjustment of m p-values (R's p.adjust(p, "holm")): sort ascending,
// p_adj(i) = max over j <= i of min(1, (m - j + 1) p(j)). NaN entries are left NaN and not counted in m.
#pragma once
#include <vector>

namespace scoring::stats {

std::vector<double> holm(const std::vector<double>& p);

}  // namespace scoring::stats
