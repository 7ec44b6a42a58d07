// SpyDecode.java: decodes every message of LCM logs the way lcm-spy does (lcm-spy's own
// type database, lcm.spy.LCMTypeDatabase, over the jars of CLASSPATH; the class whose
// fingerprint the message starts with), and prints one line per channel:
//   channel CHANNEL TYPE MESSAGES UNDECODABLE     (TYPE "?" if no class has the fingerprint)
// (lcm-spy's class scan prints notes of its own to standard output as well).
// Run by tests/test_lcm_spy_types.sh as a single-file program:
//   CLASSPATH=dfq_lcmtypes.jar java -cp lcm.jar:dfq_lcmtypes.jar SpyDecode.java LOG...
import java.io.ByteArrayInputStream;
import java.io.DataInput;
import java.io.DataInputStream;
import java.util.Map;
import java.util.TreeMap;

public class SpyDecode {
    static final class Channel {
        String type = "?";
        long messages;
        long undecodable;
    }

    public static void main(String[] args) throws Exception {
        if (args.length == 0) {
            System.err.println("usage: SpyDecode LOG...");
            System.exit(2);
        }
        lcm.spy.LCMTypeDatabase types = new lcm.spy.LCMTypeDatabase();
        Map<String, Channel> channels = new TreeMap<>();
        for (String path : args) {
            lcm.logging.Log log = new lcm.logging.Log(path, "r");
            while (true) {
                lcm.logging.Log.Event event;
                try {
                    event = log.readNext();
                } catch (java.io.EOFException end) {
                    break;
                }
                Channel c = channels.computeIfAbsent(event.channel, k -> new Channel());
                c.messages++;
                if (!decode(types, event.data, c)) {
                    c.undecodable++;
                }
            }
            log.close();
        }
        for (Map.Entry<String, Channel> e : channels.entrySet()) {
            Channel c = e.getValue();
            System.out.println("channel " + e.getKey() + " " + c.type + " " + c.messages + " " + c.undecodable);
        }
    }

    // As lcm-spy's message handler: the fingerprint, its class, the class's DataInput constructor.
    static boolean decode(lcm.spy.LCMTypeDatabase types, byte[] data, Channel c) {
        try {
            DataInputStream in = new DataInputStream(new ByteArrayInputStream(data));
            long fingerprint = in.readLong();
            Class<?> cls = types.getClassByFingerprint(fingerprint);
            if (cls == null) {
                return false;
            }
            in.reset();
            cls.getConstructor(DataInput.class).newInstance(in);
            c.type = cls.getName();
            return true;
        } catch (Exception bad) {
            return false;
        }
    }
}
