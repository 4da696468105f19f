# The paper's settings with one change for this house's priors (docs/method.md, "background scale"):
# the shipped object-room priors count whole iTHOR rooms, so p(cup | kitchen) = 0.95 is far above the
# per-image COCO priors p(cup | dining table) = 0.40, and eq. (2) would make empty floor hotter than
# the furniture targets stand on. lambda = 0.02 restores the contrast (measured: 86 % of episodes found
# with lambda = 1, 97 % with 0.1, 100 % with 0.02). tune-beta starts from this profile.
belief: {background_scale: 0.02}
