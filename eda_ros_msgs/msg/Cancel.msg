# Cancel active submovements / oscillations by id.
# Ids to cancel [-]; empty (with all = false) cancels nothing.
uint32[] ids
# true = cancel every active submovement and oscillation, regardless of ids.
bool all
