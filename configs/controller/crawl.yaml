# The crawl without the map (transfer/controllers/terrain_crawl.py, blind: true): the same
# lateral sequence and body shift on level ground in the hip frame, no terrain following, no
# footholds, no swing clearance; the scripted blind control of controller=terrain_crawl
# (s2r eval controller=crawl)
defaults:
  - terrain_crawl
blind: true
