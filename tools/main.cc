#include <iostream>
int main() { std::cout << "loopdetect\n"; return 0; }
