#include <iostream>
int main() { std::cout << "station\n"; }
