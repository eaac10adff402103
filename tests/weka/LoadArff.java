import weka.core.Instances;
import weka.core.converters.ConverterUtils.DataSource;

/** Loads an ARFF file with WEKA and prints what WEKA read: relation, attributes, instances. */
public class LoadArff {
    public static void main(String[] args) throws Exception {
        Instances data = DataSource.read(args[0]);
        System.out.println("relation " + data.relationName());
        for (int i = 0; i < data.numAttributes(); i++) {
            System.out.println("attribute " + data.attribute(i).name() + " "
                + (data.attribute(i).isNumeric() ? "numeric" : "nominal"));
        }
        System.out.println("instances " + data.numInstances());
        if (data.numInstances() > 0) System.out.println("first " + data.instance(0));
    }
}
