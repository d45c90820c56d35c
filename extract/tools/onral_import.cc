#include "common/tool.h"
int main() { return onral::RunTool("onral-import", [] { return 0; }); }
