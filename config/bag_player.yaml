# bag_player_node: play a bag back with its recorded timing (bag:=PATH on the command line).
/**/bag_player:
  ros__parameters:
    rate: 1.0                # playback speed factor (may be changed while playing)
    loop: false              # play again at the end
    passes: 0                # with loop: stop after this many passes (0 = for ever)
    start_paused: false      # wait for ~/resume
    clock: 0.0               # Hz, publish /clock with the bag time (0 = off)
    delay: 0.0               # s, wait before playing
    wait_for_subscribers: 0  # wait until each played topic has this many subscribers (0 = no)
    keep_all: true           # reliable volatile topics KEEP_ALL: a slow reliable subscriber
                             # holds the playback back instead of losing messages
    queue_depth: 1000        # depth of the KEEP_LAST publishers (best effort, transient local)
    finish_timeout: 30.0     # s, at the end wait this long for the acknowledgements
