# package consumer test: added later
