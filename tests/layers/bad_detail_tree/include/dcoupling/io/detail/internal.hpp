#pragma once
// Not installed (a detail/ folder): only the leaky header above includes it.
