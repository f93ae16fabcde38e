# dcoupling program (filled in below)
