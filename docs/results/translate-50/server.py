import sys, time, xllamacpp as x
p = x.CommonParams()
p.model.path = sys.argv[1]
p.port = int(sys.argv[2])
p.n_ctx = 8192
p.cpuparams.n_threads = 1
p.cpuparams_batch.n_threads = 1
s = x.Server(p)
print("ready", flush=True)
while True:
    time.sleep(60)
