#include <loopdetect/descriptor.h>
#include <loopdetect/scoring.h>

#include <iostream>

int main() {
  loopdetect::Descriptor256 a, b;
  b.SetBit(3);
  const int distance = loopdetect::HammingDistance(a, b);
  std::cout << "hamming " << distance << " scoring " << loopdetect::ToString(loopdetect::ScoringType::kL1) << "\n";
  return distance == 1 ? 0 : 1;
}
